// Modbus TCP or RTU server publishing the latest Measurement of every axis
// (register map: register_map.h, config/modbus-map.md).
//
// Threads: the server runs its own thread (started by start(), joined by
// stop() or the destructor), so the daemon's event loop only has to watch
// commandFd(). update() may be called from any thread and never waits for the
// server thread: it stores the measurement into a per-axis seqlock slot (a
// few dozen relaxed atomic stores, no lock, no system call, no I/O). The
// server thread reads the slots when it answers a request, so the age
// registers are computed at read time.
//
// TCP: one poll() over the listening socket and every client, all
// non-blocking; at most max_clients at once (a further connection takes the
// place of the client silent longest if that one has been silent for 1 s;
// otherwise it is accepted and closed at once, counted); a client that sends a malformed MBAP
// header, leaves a request half sent longer than request_timeout_ms, stays silent longer than
// idle_timeout_ms, or does not read its answers (its socket buffer fills) is disconnected.
// Malformed PDUs get Modbus exceptions. RTU: libmodbus frames the requests on the serial device; a
// lost device is reopened every second.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "gonio/bus/measurement.h"
#include "gonio/bus/modbus/register_map.h"

namespace gonio::bus::modbus {

struct ModbusServerConfig {
  std::string transport = "tcp";  // "tcp" or "rtu"

  // TCP. Port 502 is the Modbus standard; it needs root or
  // CAP_NET_BIND_SERVICE, so gonio defaults to 1502. Port 0 = any free port
  // (tests; ModbusServer::boundPort() tells which).
  std::string tcp_address = "127.0.0.1";  // IPv4 address to listen on, 0.0.0.0 = all
  int tcp_port = 1502;
  int max_clients = 32;           // simultaneous TCP connections
  int idle_timeout_ms = 60000;    // close a client silent this long; 0 = never
  int request_timeout_ms = 1000;  // close a client that leaves a request half sent this long

  // RTU. Modbus' own default line is 19200 baud 8E1.
  std::string rtu_device = "/dev/ttyUSB0";
  int rtu_baud = 19200;
  char rtu_parity = 'E';  // 'N', 'E' or 'O'
  int rtu_data_bits = 8;
  int rtu_stop_bits = 1;

  int unit_id = 1;                  // RTU slave address (1..247); TCP answers every unit id
  std::string word_order = "ABCD";  // "ABCD" (high word first) or "CDAB"
  int num_axes = 1;                 // axis blocks served (1..16)
  // A measurement older than this (from capture) reads as stale, not ok.
  int stale_timeout_ms = 200;

  // Empty when valid, otherwise what is wrong (one problem, in words).
  std::string validate() const;
  WordOrder wordOrder() const;  // of a valid config
};

struct ModbusServerStats {
  std::uint64_t connections_accepted = 0;
  std::uint64_t connections_refused = 0;  // over max_clients, every client active
  std::uint64_t clients_evicted = 0;      // closed for a new client (silent >= 1 s, the longest)
  std::uint64_t clients_dropped = 0;      // malformed header, half request, unread answers
  std::uint64_t clients_idle_closed = 0;
  std::uint64_t requests = 0;  // answered (normally or with an exception)
  std::uint64_t exceptions = 0;
  std::uint64_t rtu_frame_errors = 0;       // CRC errors, timeouts inside a frame
  std::uint64_t commands = 0;               // queued for the daemon
  std::uint64_t commands_refused_busy = 0;  // queue full: exception 6 to the client
  std::uint64_t updates_ignored = 0;        // update() for an axis beyond num_axes
  int clients = 0;                          // TCP connections open now
};

class ModbusServer {
 public:
  // Bound on the command queue; a write that would overflow it is refused
  // with exception 6 (server busy) and nothing of it is applied.
  static constexpr std::size_t kCommandQueueDepth = 64;

  explicit ModbusServer(ModbusServerConfig config);
  ~ModbusServer();  // stop()s
  ModbusServer(const ModbusServer&) = delete;
  ModbusServer& operator=(const ModbusServer&) = delete;

  // Validates the config, opens the socket / serial device and starts the
  // thread. False with error() set if it cannot.
  bool start();
  void stop();
  std::string error() const;
  int boundPort() const;  // TCP port listened on (after start), else 0

  // Publishes the latest measurement of m.axis. Any thread; one writer per
  // axis at a time (two writers of one axis spin on each other, briefly).
  void update(const Measurement& m);

  // The settings in effect for an axis (after the daemon applied a command,
  // or at start from its state directory); shown in the settings registers.
  // An accepted write shows its value at once; this call overrides it.
  void setAxisSettings(int axis, const AxisSettings& settings);

  // Readable (eventfd) while commands are queued; takeCommands() drains the
  // queue and resets it. Commands of one request keep their order.
  int commandFd() const;
  std::vector<ModbusCommand> takeCommands();

  ModbusServerStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gonio::bus::modbus
