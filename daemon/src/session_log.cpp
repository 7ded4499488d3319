#include "gonio/daemon/session_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>

#include "gonio/io/atomic_file.h"

namespace gonio::daemon {

const char* SessionLog::header() {
  return "axis,counter,sequence,t_capture_wall_ns,t_capture_mono_ns,t_arrival_mono_ns,t_result_"
         "mono_ns,t_published_mono_ns,valid,angle_deg,rate_deg_s,sigma_deg,points,status,truth_"
         "angle_deg,rate_valid,rate_sigma_deg_s\n";
}

namespace {

int printRow(char* buf, size_t size, const bus::Measurement& m, std::int64_t t_published_mono_ns) {
  return std::snprintf(
      buf, size, "%d,%u,%llu,%lld,%lld,%lld,%lld,%lld,%d,%.6f,%.6f,%.6f,%u,%u,%.6f,%d,%.6f\n",
      m.axis, m.counter, static_cast<unsigned long long>(m.sequence),
      static_cast<long long>(m.t_capture_wall_ns), static_cast<long long>(m.t_capture_mono_ns),
      static_cast<long long>(m.t_arrival_mono_ns), static_cast<long long>(m.t_result_mono_ns),
      static_cast<long long>(t_published_mono_ns), m.valid ? 1 : 0, m.angle_deg, m.rate_deg_s,
      m.sigma_deg, m.points, m.status, m.truth_angle_deg, m.rate_valid ? 1 : 0, m.rate_sigma_deg_s);
}

}  // namespace

std::string SessionLog::formatRow(const bus::Measurement& m, std::int64_t t_published_mono_ns) {
  char buf[512];
  const int n = printRow(buf, sizeof buf, m, t_published_mono_ns);
  if (n < 0) return {};
  if (static_cast<size_t>(n) < sizeof buf) return std::string(buf, static_cast<size_t>(n));
  // Only a huge value (|angle| > 1e300 printed with %f) gets here.
  std::string s(static_cast<size_t>(n) + 1, '\0');
  printRow(s.data(), s.size(), m, t_published_mono_ns);
  s.resize(static_cast<size_t>(n));
  return s;
}

namespace {

// The first line of an existing regular file, with its newline ("" if none).
std::string firstLine(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (!f) return {};
  char buf[1024];
  std::string line = std::fgets(buf, sizeof buf, f) ? buf : "";
  std::fclose(f);
  return line;
}

// A log of other columns is renamed to <path>.<unix time>.old, not appended to.
std::string setAsideOlderLog(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) == 0)
    return {};
  if (firstLine(path) == SessionLog::header()) return {};
  const std::string aside = path + "." + std::to_string(std::time(nullptr)) + ".old";
  std::filesystem::rename(path, aside, ec);
  if (ec) return {};
  return path + ": its columns are not this version's; kept as " + aside + ", a new log started";
}

}  // namespace

io::Result<std::unique_ptr<SessionLog>> SessionLog::open(const std::string& path,
                                                         std::string* note) {
  const std::string aside = setAsideOlderLog(path);
  if (note) *note = aside;
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return io::Error{path + ": cannot open the session log: " + std::strerror(errno)};
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size == 0)
    (void)io::writeAll(fd, header(), std::strlen(header()));  // as before: best effort
  return std::unique_ptr<SessionLog>(new SessionLog(fd));
}

SessionLog::~SessionLog() {
  flush();
  ::close(fd_);
}

void SessionLog::write(const bus::Measurement& m, std::int64_t t_published_mono_ns) {
  char buf[512];  // every row of finite values fits: no allocation per measurement
  const int n = printRow(buf, sizeof buf, m, t_published_mono_ns);
  if (n >= 0 && static_cast<size_t>(n) < sizeof buf)
    pending_.append(buf, static_cast<size_t>(n));
  else
    pending_ += formatRow(m, t_published_mono_ns);
  if (pending_.size() >= kFlushBytes) flush();
}

// One write(2) of whole rows (O_APPEND): a reader sees complete lines.
void SessionLog::flush() {
  if (pending_.empty()) return;
  (void)io::writeAll(fd_, pending_.data(), pending_.size());  // as before: best effort
  pending_.clear();
}

}  // namespace gonio::daemon
