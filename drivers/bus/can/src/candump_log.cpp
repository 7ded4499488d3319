#include "gonio/bus/can/candump_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "gonio/base/clock.h"

namespace gonio::bus::can {

const char* toString(BusState state) {
  switch (state) {
    case BusState::kActive:
      return "active";
    case BusState::kErrorWarning:
      return "error-warning";
    case BusState::kErrorPassive:
      return "error-passive";
    case BusState::kBusOff:
      return "bus-off";
    case BusState::kDown:
      return "down";
  }
  return "?";
}

std::string CandumpLogConfig::validate() const {
  std::string err;
  auto add = [&](const std::string& s) { err += (err.empty() ? "" : "; ") + s; };
  if (path.empty()) add("path is empty (name the candump log file)");
  if (interface.empty() || interface.size() > 15 ||
      interface.find_first_of(" \t\n()#") != std::string::npos)
    add("interface \"" + interface + "\" must be 1..15 characters without spaces, '(', ')' or '#'");
  if (sync_interval_ms < 0) add("sync_interval_ms is negative (0 = never sync)");
  if (max_bytes != 0 && max_bytes < 4096)
    add("max_bytes is " + std::to_string(max_bytes) + ", must be 0 (no bound) or at least 4096");
  return err;
}

std::string CandumpLogWriter::formatLine(const CanFrame& f, std::int64_t t_wall_ns,
                                         const std::string& interface) {
  if (t_wall_ns < 0) t_wall_ns = 0;
  char buf[96];
  int n = std::snprintf(buf, sizeof buf, "(%010lld.%06lld) %s ",
                        static_cast<long long>(t_wall_ns / 1000000000),
                        static_cast<long long>((t_wall_ns % 1000000000) / 1000), interface.c_str());
  std::string line(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
  n = f.extended ? std::snprintf(buf, sizeof buf, "%08X#", f.id & kMaxExtendedId)
                 : std::snprintf(buf, sizeof buf, "%03X#", f.id & kMaxStandardId);
  line.append(buf, n);
  static constexpr char kHex[] = "0123456789ABCDEF";
  const int dlc = f.dlc > 8 ? 8 : f.dlc;
  for (int i = 0; i < dlc; ++i) {
    line.push_back(kHex[f.data[i] >> 4]);
    line.push_back(kHex[f.data[i] & 0xF]);
  }
  line.push_back('\n');
  return line;
}

std::unique_ptr<CandumpLogWriter> CandumpLogWriter::open(const CandumpLogConfig& config,
                                                         std::string* error, WallClock clock) {
  const std::string invalid = config.validate();
  if (!invalid.empty()) {
    if (error) *error = "candump log: " + invalid;
    return nullptr;
  }
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | (config.append ? O_APPEND : O_TRUNC);
  const int fd = ::open(config.path.c_str(), flags, 0644);
  if (fd < 0) {
    if (error) *error = "cannot open candump log '" + config.path + "': " + std::strerror(errno);
    return nullptr;
  }
  // O_TRUNC without O_APPEND: append from here on (each line one write at the end).
  if (!config.append) fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_APPEND);
  struct stat st {};
  const std::uint64_t size = fstat(fd, &st) == 0 ? static_cast<std::uint64_t>(st.st_size) : 0;
  if (!clock) clock = [] { return base::realtimeNs(); };
  return std::unique_ptr<CandumpLogWriter>(
      new CandumpLogWriter(config, fd, size, std::move(clock)));
}

CandumpLogWriter::CandumpLogWriter(const CandumpLogConfig& config, int fd, std::uint64_t size,
                                   WallClock clock)
    : config_(config),
      fd_(fd),
      size_(size),
      clock_(std::move(clock)),
      last_sync_ns_(base::monotonicNs()) {}

CandumpLogWriter::~CandumpLogWriter() {
  if (fd_ >= 0) {
    if (dirty_) fdatasync(fd_);
    ::close(fd_);
  }
}

bool CandumpLogWriter::rotate() {
  const std::string old = config_.path + ".1";
  if (fdatasync(fd_) != 0 || std::rename(config_.path.c_str(), old.c_str()) != 0) {
    error_ = "cannot rotate candump log '" + config_.path + "' to '" + old +
             "': " + std::strerror(errno);
    return false;
  }
  const int fd =
      ::open(config_.path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) {
    error_ =
        "cannot open candump log '" + config_.path + "' after rotating: " + std::strerror(errno);
    return false;  // keep writing to the renamed file rather than losing frames
  }
  ::close(fd_);
  fd_ = fd;
  size_ = 0;
  dirty_ = false;
  return true;
}

WriteResult CandumpLogWriter::write(const CanFrame& frame) {
  const std::string line = formatLine(frame, clock_(), config_.interface);
  if (config_.max_bytes != 0 && size_ > 0 && size_ + line.size() > config_.max_bytes) rotate();
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      error_ = "cannot write candump log '" + config_.path + "': " + std::strerror(errno);
      ++counters_.write_errors;
      return WriteResult::kError;
    }
    done += static_cast<std::size_t>(n);
  }
  size_ += line.size();
  dirty_ = true;
  ++counters_.frames_written;
  if (config_.sync_interval_ms > 0) {
    const std::int64_t now = base::monotonicNs();
    if (now - last_sync_ns_ >= std::int64_t{config_.sync_interval_ms} * 1000000) {
      fdatasync(fd_);
      last_sync_ns_ = now;
      dirty_ = false;
    }
  }
  return WriteResult::kOk;
}

}  // namespace gonio::bus::can
