// The candump-log transport: one line per frame in can-utils' log format
//   (1700000000.123456) can0 121#0102030405060708      (standard id: 3 hex digits)
//   (1700000000.123456) can0 00000121#0102030405060708 (extended id: 8 hex digits)
// replayable with `canplayer -I FILE` and decodable with cantools and
// config/gonio.dbc. A real output a user can select, and the fake bus of the tests.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "gonio/bus/can/transport.h"

namespace gonio::bus::can {

struct CandumpLogConfig {
  std::string path;                // the log file (created if missing)
  std::string interface = "can0";  // name written in each line (canplayer maps it with IF=can0)
  bool append = true;              // false: truncate an existing file at open
  // Each line is written with one write(2) (nothing buffered in the process,
  // so nothing is lost if goniod crashes); fdatasync at most this often so a
  // power cut loses at most this much. 0 = never sync.
  int sync_interval_ms = 1000;
  // Bound on the file: when a line would take it past this size, the file is
  // renamed to PATH.1 (replacing an older one) and a new one started. 0 = no bound.
  std::uint64_t max_bytes = std::uint64_t{1} << 30;
  std::string validate() const;
};

class CandumpLogWriter final : public CanTransport {
 public:
  // Clock for the line timestamps and the sync interval; default CLOCK_REALTIME.
  using WallClock = std::function<std::int64_t()>;  // ns since the Unix epoch

  // nullptr with *error set (naming the file and why) if it cannot be opened.
  static std::unique_ptr<CandumpLogWriter> open(const CandumpLogConfig& config, std::string* error,
                                                WallClock clock = {});
  ~CandumpLogWriter() override;
  CandumpLogWriter(const CandumpLogWriter&) = delete;
  CandumpLogWriter& operator=(const CandumpLogWriter&) = delete;

  WriteResult write(const CanFrame& frame) override;
  const CanCounters& counters() const override { return counters_; }
  const std::string& error() const override { return error_; }

  // One log line (with '\n') for `frame` at `t_wall_ns`; exposed for tests.
  static std::string formatLine(const CanFrame& frame, std::int64_t t_wall_ns,
                                const std::string& interface);

 private:
  CandumpLogWriter(const CandumpLogConfig& config, int fd, std::uint64_t size, WallClock clock);
  bool rotate();

  CandumpLogConfig config_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
  WallClock clock_;
  std::int64_t last_sync_ns_ = 0;
  bool dirty_ = false;
  CanCounters counters_;
  std::string error_;
};

}  // namespace gonio::bus::can
