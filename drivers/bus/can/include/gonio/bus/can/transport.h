// One interface for every CAN transport: SocketCAN (can0, vcan0) and the
// candump-format log file. The daemon owns one per configured output and
// drives it from its event loop: write() never blocks for more than the
// transport's bounded retry budget (~1 ms), receive() never blocks.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "gonio/bus/can/frame.h"

namespace gonio::bus::can {

enum class WriteResult {
  kOk,       // handed to the kernel / written to the file
  kDropped,  // not sent: queue full after the retry budget, bus-off, or interface down (counted)
  kError,    // not sent: any other failure; error() says why (counted)
};

enum class BusState {
  kActive,        // error-active, frames go out
  kErrorWarning,  // controller error counters >= 96
  kErrorPassive,  // controller error counters >= 128
  kBusOff,        // controller off the bus; frames are dropped until it recovers
  kDown,          // interface missing or down; the transport re-opens it periodically
};
const char* toString(BusState state);

// Monotone counters (wrap only after 2^64).
struct CanCounters {
  std::uint64_t frames_written = 0;
  std::uint64_t frames_dropped = 0;   // WriteResult::kDropped
  std::uint64_t write_errors = 0;     // WriteResult::kError
  std::uint64_t write_retries = 0;    // extra attempts after EAGAIN/ENOBUFS
  std::uint64_t bus_off_events = 0;   // transitions into kBusOff
  std::uint64_t error_frames = 0;     // CAN error frames received
  std::uint64_t frames_received = 0;  // data frames handed out by receive()
  std::uint64_t rx_overflows = 0;     // frames the kernel dropped on our receive queue
                                      // (SO_RXQ_OVFL: known when the next frame arrives)
  std::uint64_t reopens = 0;          // successful re-opens after the interface went away
};

struct ReceivedCanFrame {
  CanFrame frame;
  std::int64_t t_rx_wall_ns = 0;  // CLOCK_REALTIME when the kernel received it
  bool kernel_timestamp = false;  // t_rx_wall_ns from SO_TIMESTAMPNS (else read time)
};

class CanTransport {
 public:
  virtual ~CanTransport() = default;
  virtual WriteResult write(const CanFrame& frame) = 0;
  // Next received data frame, or nullopt when none is queued. Error frames are
  // consumed here (they update state() and the counters), so call it whenever
  // receiveFd() polls readable, until it returns nullopt.
  virtual std::optional<ReceivedCanFrame> receive() { return std::nullopt; }
  // A file descriptor to poll for POLLIN, or -1 if the transport receives nothing.
  // May change after a re-open: poll it afresh after every write()/receive().
  virtual int receiveFd() const { return -1; }
  virtual BusState state() const { return BusState::kActive; }
  virtual const CanCounters& counters() const = 0;
  // The last error, in words (empty if none).
  virtual const std::string& error() const = 0;
};

}  // namespace gonio::bus::can
