#include "gonio/daemon/session_log.h"

#include <cerrno>
#include <cstring>
#include <filesystem>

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

io::Result<std::unique_ptr<SessionLog>> SessionLog::open(const std::string& path) {
  std::error_code ec;
  const bool fresh = !std::filesystem::exists(path, ec);
  std::FILE* f = std::fopen(path.c_str(), "a");
  if (!f) return io::Error{path + ": cannot open the session log: " + std::strerror(errno)};
  if (fresh) std::fputs(header(), f);
  return std::unique_ptr<SessionLog>(new SessionLog(f));
}

SessionLog::~SessionLog() { std::fclose(f_); }

void SessionLog::write(const bus::Measurement& m, std::int64_t t_published_mono_ns) {
  char buf[512];  // every row of finite values fits: no allocation per measurement
  const int n = printRow(buf, sizeof buf, m, t_published_mono_ns);
  if (n >= 0 && static_cast<size_t>(n) < sizeof buf)
    std::fwrite(buf, 1, static_cast<size_t>(n), f_);
  else
    std::fputs(formatRow(m, t_published_mono_ns).c_str(), f_);
}

void SessionLog::flush() { std::fflush(f_); }

}  // namespace gonio::daemon
