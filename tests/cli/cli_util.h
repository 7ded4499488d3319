// Helpers for the CLI tests: a temporary folder per test and running the
// real `gonio` binary with its stdout and stderr captured.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

// `haystack` contains `needle` (no gmock in the test link).
#define EXPECT_CONTAINS(haystack, needle)                                       \
  EXPECT_NE(std::string(haystack).find(std::string(needle)), std::string::npos) \
      << "expected to find \"" << (needle) << "\" in \"" << (haystack) << "\""

// The command succeeded; otherwise show its exit code and output.
#define ASSERT_RUN_OK(r) ASSERT_EQ((r).code, 0) << ::gonio::test::describe(r)

namespace gonio::test {

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void spit(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// The text of a cv::FileStorage file with element `index` of the data list of
// matrix node `node` moved by `delta` (e.g. a calibration's cx or k1, to make
// a camera that moved or a lens model that is off); empty if there is none.
inline std::string withMatrixElementShifted(const std::string& text, const std::string& node,
                                            size_t index, double delta) {
  const size_t at = text.find(node + ":");
  if (at == std::string::npos) return {};
  const size_t open = text.find('[', text.find("data:", at));
  const size_t close = open == std::string::npos ? open : text.find(']', open);
  if (close == std::string::npos) return {};
  std::vector<std::string> items;
  std::istringstream list(text.substr(open + 1, close - open - 1));
  for (std::string item; std::getline(list, item, ',');) items.push_back(item);
  if (index >= items.size()) return {};
  std::ostringstream v;
  v << std::setprecision(17) << std::stod(items[index]) + delta;
  items[index] = " " + v.str();
  std::string joined;
  for (size_t i = 0; i < items.size(); ++i) joined += (i ? "," : "") + items[i];
  return text.substr(0, open + 1) + joined + text.substr(close);
}

inline std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string l;
  while (std::getline(in, l)) out.push_back(l);
  return out;
}

// A fresh folder, removed at the end of the test unless it failed.
class TempDir {
 public:
  TempDir() {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base && *base ? base : "/tmp") + "/gonio_cli_XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    path_ = ::mkdtemp(buf.data());
  }
  ~TempDir() {
    if (!::testing::Test::HasFailure()) {
      std::error_code ec;
      std::filesystem::remove_all(path_, ec);
    } else {
      std::fprintf(stderr, "kept %s for inspection\n", path_.c_str());
    }
  }
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& leaf) const { return path_ + "/" + leaf; }

 private:
  std::string path_;
};

struct RunResult {
  int code = -1;
  std::string out, err;
  std::vector<std::string> errorLines() const {
    std::vector<std::string> e;
    for (const auto& l : lines(err))
      if (l.rfind("gonio: error:", 0) == 0) e.push_back(l);
    return e;
  }
};

inline std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'')
      q += "'\\''";
    else
      q += c;
  }
  return q + "'";
}

inline std::string gonioBinary() { return std::string(GONIO_BINARY_DIR) + "/bin/gonio"; }

// Runs `gonio args...` in `dir`.
inline RunResult runGonio(const TempDir& dir, const std::vector<std::string>& args) {
  static int n = 0;
  // Built piecewise: GCC 12 gives a -Wrestrict false positive on "literal" + string.
  const std::string out = dir / std::string(".stdout").append(std::to_string(n));
  const std::string err = dir / std::string(".stderr").append(std::to_string(n));
  ++n;
  std::string cmd = "cd " + quote(dir.path()) + " && " + quote(gonioBinary());
  for (const auto& a : args) cmd += " " + quote(a);
  cmd += " >" + quote(out) + " 2>" + quote(err) + " </dev/null";
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

inline std::string describe(const RunResult& r) {
  return "exit " + std::to_string(r.code) + "\nstdout:\n" + r.out + "\nstderr:\n" + r.err;
}

}  // namespace gonio::test
