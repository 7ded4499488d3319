// A ModbusServer driven from stdin, for the client-side tests (pymodbus,
// mbpoll, RTU over socat). Prints "listening <port|device>" when serving,
// then one line per stdin command and "command <axis> <kind> <value>" for
// every command a client writes.
//
// stdin, one per line:
//   update AXIS SEQ COUNTER ANGLE RATE SIGMA POINTS STATUS VALID RATE_VALID   -> "ok"
//   settings AXIS OFFSET DIRECTION ENABLED                         -> "ok"
//   stats     -> "stats accepted=.. refused=.. dropped=.. requests=.. exceptions=.. commands=.."
//   quit (or end of input)
// --changing HZ adds a thread publishing a sine on every axis at HZ.
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include "gonio/base/clock.h"
#include "gonio/bus/modbus/modbus_server.h"

namespace gm = gonio::bus::modbus;

namespace {

int usage(const char* why) {
  std::fprintf(stderr,
               "modbus_test_server: %s\n"
               "usage: modbus_test_server [--transport tcp|rtu] [--port N] [--device PATH]\n"
               "  [--baud N] [--parity N|E|O] [--unit-id N] [--axes N] [--word-order ABCD|CDAB]\n"
               "  [--stale-ms N] [--max-clients N] [--changing HZ]\n",
               why);
  return 2;
}

// One option and its value into the config; false when the option is unknown.
bool setOption(const std::string& a, const std::string& v, gm::ModbusServerConfig* cfg,
               double* changing_hz) {
  if (a == "--transport")
    cfg->transport = v;
  else if (a == "--port")
    cfg->tcp_port = std::stoi(v);
  else if (a == "--device")
    cfg->rtu_device = v;
  else if (a == "--baud")
    cfg->rtu_baud = std::stoi(v);
  else if (a == "--parity")
    cfg->rtu_parity = v.empty() ? '?' : v[0];
  else if (a == "--unit-id")
    cfg->unit_id = std::stoi(v);
  else if (a == "--axes")
    cfg->num_axes = std::stoi(v);
  else if (a == "--word-order")
    cfg->word_order = v;
  else if (a == "--stale-ms")
    cfg->stale_timeout_ms = std::stoi(v);
  else if (a == "--max-clients")
    cfg->max_clients = std::stoi(v);
  else if (a == "--changing")
    *changing_hz = std::stod(v);
  else
    return false;
  return true;
}

// The command line; 0 when it is good, else the exit code (after the usage).
int parseArgs(int argc, char** argv, gm::ModbusServerConfig* cfg, double* changing_hz) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return usage(("missing value after " + a).c_str());
    const std::string v = argv[++i];
    if (!setOption(a, v, cfg, changing_hz)) return usage(("unknown option " + a).c_str());
  }
  return 0;
}

// Publishes a sine on every axis at `hz` until `done`.
void publishSine(gm::ModbusServer& server, int num_axes, double hz, const std::atomic<bool>& done) {
  const auto period = std::chrono::duration<double>(1.0 / hz);
  for (std::uint32_t k = 1; !done.load(); ++k) {
    for (int axis = 0; axis < num_axes; ++axis) {
      gonio::bus::Measurement m;
      m.axis = axis;
      m.sequence = k;
      m.counter = k;
      m.t_capture_mono_ns = gonio::base::monotonicNs();
      m.t_capture_wall_ns = gonio::base::realtimeNs();
      m.t_result_mono_ns = m.t_capture_mono_ns;
      m.angle_deg = 30.0 * std::sin(0.01 * k) + axis;
      m.rate_deg_s = 30.0 * 0.01 * hz * std::cos(0.01 * k);
      m.sigma_deg = 0.002;
      m.points = 48;
      m.valid = true;
      m.rate_valid = true;
      m.status = gonio::bus::kStatusOk;
      server.update(m);
    }
    std::this_thread::sleep_for(period);
  }
}

void updateCommand(gm::ModbusServer& server, std::istringstream& line) {
  gonio::bus::Measurement m;
  int valid = 0, rate_valid = 0;
  line >> m.axis >> m.sequence >> m.counter >> m.angle_deg >> m.rate_deg_s >> m.sigma_deg >>
      m.points >> m.status >> valid >> rate_valid;
  m.valid = valid != 0;
  m.rate_valid = rate_valid != 0;
  m.t_capture_mono_ns = gonio::base::monotonicNs();
  m.t_capture_wall_ns = gonio::base::realtimeNs();
  m.t_result_mono_ns = m.t_capture_mono_ns;
  if (!line)
    std::printf("error: update AXIS SEQ COUNTER ANGLE RATE SIGMA POINTS STATUS VALID RATE_VALID\n");
  else
    server.update(m), std::printf("ok\n");
}

void settingsCommand(gm::ModbusServer& server, std::istringstream& line) {
  int axis = 0, enabled = 1;
  gm::AxisSettings s;
  line >> axis >> s.tare_offset_deg >> s.direction >> enabled;
  s.enabled = enabled != 0;
  server.setAxisSettings(axis, s);
  std::printf("ok\n");
}

void statsCommand(const gm::ModbusServer& server) {
  const auto s = server.stats();
  std::printf(
      "stats accepted=%llu refused=%llu dropped=%llu requests=%llu exceptions=%llu "
      "commands=%llu rtu_errors=%llu\n",
      static_cast<unsigned long long>(s.connections_accepted),
      static_cast<unsigned long long>(s.connections_refused),
      static_cast<unsigned long long>(s.clients_dropped),
      static_cast<unsigned long long>(s.requests), static_cast<unsigned long long>(s.exceptions),
      static_cast<unsigned long long>(s.commands),
      static_cast<unsigned long long>(s.rtu_frame_errors));
}

// One stdin line; false on "quit".
bool handleLine(gm::ModbusServer& server, const std::string& text) {
  std::istringstream line(text);
  std::string verb;
  line >> verb;
  if (verb == "update") {
    updateCommand(server, line);
  } else if (verb == "settings") {
    settingsCommand(server, line);
  } else if (verb == "stats") {
    statsCommand(server);
  } else if (verb == "quit") {
    return false;
  } else if (!verb.empty()) {
    std::printf("error: unknown command %s\n", verb.c_str());
  }
  std::fflush(stdout);
  return true;
}

// Serves stdin commands and prints client commands until "quit" or end of input.
void serve(gm::ModbusServer& server) {
  std::string pending;
  bool quit = false;
  while (!quit) {
    pollfd p[2] = {{0, POLLIN, 0}, {server.commandFd(), POLLIN, 0}};
    if (::poll(p, 2, -1) < 0) break;
    if (p[1].revents & POLLIN) {
      for (const gm::ModbusCommand& c : server.takeCommands())
        std::printf("command %d %s %g\n", c.axis, gm::toString(c.kind).c_str(), c.value);
      std::fflush(stdout);
    }
    if (!(p[0].revents & (POLLIN | POLLHUP))) continue;
    char buf[4096];
    const ssize_t n = ::read(0, buf, sizeof buf);
    if (n <= 0) break;
    pending.append(buf, static_cast<std::size_t>(n));
    std::size_t eol;
    while (!quit && (eol = pending.find('\n')) != std::string::npos) {
      const std::string text = pending.substr(0, eol);
      pending.erase(0, eol + 1);
      quit = !handleLine(server, text);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  gm::ModbusServerConfig cfg;
  cfg.tcp_port = 0;
  double changing_hz = 0;
  if (const int rc = parseArgs(argc, argv, &cfg, &changing_hz)) return rc;
  gm::ModbusServer server(cfg);
  if (!server.start()) {
    std::fprintf(stderr, "modbus_test_server: %s\n", server.error().c_str());
    return 1;
  }
  if (cfg.transport == "tcp")
    std::printf("listening %d\n", server.boundPort());
  else
    std::printf("listening %s\n", cfg.rtu_device.c_str());
  std::fflush(stdout);

  std::atomic<bool> done{false};
  std::thread changer;
  if (changing_hz > 0)
    changer = std::thread([&] { publishSine(server, cfg.num_axes, changing_hz, done); });
  serve(server);
  done = true;
  if (changer.joinable()) changer.join();
  server.stop();
  return 0;
}
