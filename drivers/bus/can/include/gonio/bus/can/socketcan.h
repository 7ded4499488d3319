// The SocketCAN transport: one raw CAN socket bound to an interface (can0,
// vcan0), non-blocking. Single-threaded: the daemon's event loop calls
// write(), polls receiveFd() and calls receive() (which also consumes the
// error frames that drive state()), all from one thread.
//
// Limits: one write() spends at most retry_budget_us (and max_retries extra
// attempts) on a full queue (EAGAIN: socket send buffer; ENOBUFS: the
// interface's transmit queue), then drops the frame and counts it. While the
// controller is bus-off or the interface is down, frames are dropped at once
// (a stale angle must not wait in a queue and go out after recovery).
// After a drop, writes that follow within retry_budget_us of the last drop
// try once without waiting (until one succeeds), so a burst of frames into a
// full queue stalls the caller ~retry_budget_us in total, not per frame.
// Recovery: the kernel's CAN_ERR_RESTARTED error frame (set `restart-ms` on
// the interface), or a check of the interface flags (up and running) every
// probe_interval_ms; an interface that disappears (USB adapter unplugged) is
// re-opened by name every probe_interval_ms.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "gonio/bus/can/transport.h"

namespace gonio::bus::can {

struct SocketCanConfig {
  std::string interface = "can0";
  // Data frames to receive (e.g. CanEncoder::commandIds()), all of one id width.
  // Empty: receive only error frames.
  std::vector<std::uint32_t> rx_ids;
  bool rx_extended = false;
  int retry_budget_us = 1000;   // longest one write() waits on a full queue
  int max_retries = 3;          // extra attempts within that budget
  int probe_interval_ms = 200;  // bus-off / down: how often to check for recovery
  int sndbuf_bytes = 0;         // socket send buffer; 0 = kernel default
  std::string validate() const;
};

class SocketCanTransport final : public CanTransport {
 public:
  // nullptr with *error set if the kernel has no CAN (AF_CAN), the interface
  // does not exist, or the socket cannot be set up. An interface that exists
  // but is down opens fine, in state kDown.
  static std::unique_ptr<SocketCanTransport> open(const SocketCanConfig& config,
                                                  std::string* error);
  ~SocketCanTransport() override;
  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;

  WriteResult write(const CanFrame& frame) override;
  std::optional<ReceivedCanFrame> receive() override;
  int receiveFd() const override { return fd_; }
  BusState state() const override { return state_; }
  const CanCounters& counters() const override { return counters_; }
  const std::string& error() const override { return error_; }

 private:
  explicit SocketCanTransport(const SocketCanConfig& config) : config_(config) {}
  bool openSocket(std::string* error);
  void closeSocket();
  void probe(std::int64_t now_ns);  // bus-off / down: check flags, re-open if needed
  void handleErrorFrame(std::uint32_t can_id, const std::uint8_t* data, std::int64_t now_ns);
  void enterDown(const std::string& why, bool reopen);
  enum class Flags { kUnknown, kDown, kNoCarrier, kRunning };
  Flags interfaceFlags() const;
  void applyFlags(Flags flags);

  SocketCanConfig config_;
  int fd_ = -1;
  unsigned ifindex_ = 0;
  BusState state_ = BusState::kActive;
  bool need_reopen_ = false;
  std::int64_t next_probe_ns_ = 0;     // CLOCK_MONOTONIC
  std::int64_t no_wait_until_ns_ = 0;  // CLOCK_MONOTONIC; see write()
  std::uint64_t rx_ovfl_base_ = 0;     // overflows counted on sockets closed before
  CanCounters counters_;
  std::string error_;
};

}  // namespace gonio::bus::can
