#include "gonio/io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace gonio::io {
namespace fs = std::filesystem;

namespace {
std::string errnoText() { return std::strerror(errno); }

// A FIFO, a terminal, /dev/stdout: written in place (replacing it would
// turn a device into a file); nothing to make atomic.
Status writeInPlace(const std::string& path, const std::string& contents) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return Error{path + ": cannot write: " + errnoText()};
  Status st = writeAll(fd, contents.data(), contents.size());
  ::close(fd);
  if (!st) return Error{path + ": cannot write: " + st.error()};
  return okStatus();
}

Status replaceAtomically(const std::string& path, const std::string& contents);
}  // namespace

Status writeAll(int fd, const char* p, size_t left) {
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return Error{errnoText()};
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  return okStatus();
}

Result<std::string> resolveOutputPath(const std::string& path) {
  if (path.empty()) return Error{"no output file named (an empty path)"};
  fs::path p(path);
  for (int hops = 0; hops < 40; ++hops) {
    std::error_code ec;
    if (!fs::is_symlink(p, ec)) return p.string();
    const fs::path link = fs::read_symlink(p, ec);
    if (ec) return Error{path + ": cannot read the link " + p.string() + ": " + ec.message()};
    p = link.is_absolute() ? link : p.parent_path() / link;
  }
  return Error{path + ": too many levels of symbolic links"};
}

Status writeFileAtomically(const std::string& path, const std::string& contents) {
  auto resolved = resolveOutputPath(path);
  if (!resolved) return Error{resolved.error()};
  std::error_code ec;
  const auto kind = fs::status(resolved.value(), ec).type();
  if (kind != fs::file_type::not_found && kind != fs::file_type::regular &&
      kind != fs::file_type::directory && kind != fs::file_type::none)
    return writeInPlace(resolved.value(), contents);
  return replaceAtomically(resolved.value(), contents);
}

namespace {
Status replaceAtomically(const std::string& path, const std::string& contents) {
  const fs::path target(path);
  fs::path dir = target.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return Error{path + ": cannot write: directory " + dir.string() + " does not exist"};
  if (fs::is_directory(target, ec)) return Error{path + ": cannot write: is a directory"};

  // Hidden temporary name in the same directory, so rename() stays atomic.
  std::string leaf = ".";  // appended piecewise: GCC 12 -Wrestrict false positive on a + b + c
  leaf.append(target.filename().string()).append(".tmp.XXXXXX");
  std::string tmpl = (dir / leaf).string();
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) return Error{path + ": cannot write: " + errnoText()};
  const std::string tmp(name.data());
  auto fail = [&](const std::string& what) {
    const std::string msg = path + ": cannot write: " + what;
    ::close(fd);
    ::unlink(tmp.c_str());
    return Error{msg};
  };
  // mkstemp creates 0600; give the file the usual permissions (umask applies).
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::fchmod(fd, 0666 & ~mask);

  if (Status st = writeAll(fd, contents.data(), contents.size()); !st) return fail(st.error());
  if (::fsync(fd) != 0) return fail(errnoText());
  if (::close(fd) != 0) {
    const std::string msg = path + ": cannot write: " + errnoText();
    ::unlink(tmp.c_str());
    return Error{msg};
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string msg = path + ": cannot write: " + errnoText();
    ::unlink(tmp.c_str());
    return Error{msg};
  }
  // Make the rename durable; failure here does not undo a complete file.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return okStatus();
}
}  // namespace

Status checkOutputPath(const std::string& out, const std::vector<std::string>& inputs) {
  auto resolved = resolveOutputPath(out);
  if (!resolved) return Error{resolved.error()};
  const fs::path target(resolved.value());
  std::error_code ec;
  for (const std::string& in : inputs) {
    if (in.empty()) continue;
    const bool same = fs::exists(target, ec) && fs::exists(in, ec)
                          ? fs::equivalent(target, in, ec)
                          : fs::weakly_canonical(target, ec) == fs::weakly_canonical(in, ec);
    if (same) return Error{out + ": is also an input (" + in + "); it would be overwritten"};
  }
  if (fs::is_directory(target, ec)) return Error{out + ": is a folder, expected a file"};
  if (fs::exists(target, ec) && !fs::is_regular_file(target, ec)) {
    if (::access(target.c_str(), W_OK) != 0) return Error{out + ": cannot write: " + errnoText()};
    return okStatus();
  }
  fs::path dir = target.parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec))
    return Error{out + ": cannot write: folder " + dir.string() + " does not exist"};
  // A real probe, not access(2): root passes access() on /proc or a
  // read-only mount, where creating the file still fails.
  std::string probe = (dir / ".gonio-probe.XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  if (fd < 0) return Error{out + ": cannot write in folder " + dir.string() + ": " + errnoText()};
  ::close(fd);
  ::unlink(probe.c_str());
  return okStatus();
}

Result<std::string> readWholeFile(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return Error{path + ": no such file"};
  if (fs::is_directory(path, ec)) return Error{path + ": is a directory, expected a file"};
  const auto size = fs::file_size(path, ec);
  if (!ec && size > kMaxInputFileBytes)
    return Error{path + ": too large (" + std::to_string(size >> 20) + " MiB; the limit is " +
                 std::to_string(kMaxInputFileBytes >> 20) + " MiB)"};
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{path + ": cannot open: " + errnoText()};
  // Read straight into the string when the size is known (no stream buffer
  // in between: images are read this way, one per frame); a file that grows
  // meanwhile or has no size (a pipe) is read to its end.
  std::string text;
  if (!ec) {
    text.resize(size);
    in.read(text.data(), static_cast<std::streamsize>(size));
    text.resize(static_cast<size_t>(in.gcount()));
    if (in.bad()) return Error{path + ": read error"};
    if (!in) return text;  // ended before `size` bytes: the file shrank
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Error{path + ": read error"};
  return text + ss.str();
}

}  // namespace gonio::io
