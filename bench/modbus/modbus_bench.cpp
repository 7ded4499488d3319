// Speed of the Modbus server (plain main, prints Markdown tables):
//   1. update() cost, alone and while TCP clients poll flat out;
//   2. request latency and throughput of FC 4 reads of one axis block
//      (37 registers) with 1, 8 and 32 clients polling flat out;
//   3. latency from update() to the first client read that shows it, with a
//      client polling every 1 ms (what a bench PC polling fast would see).
//   build-modbus/bin/modbus_bench [seconds per row, default 2]
// The server listens on a free port of 127.0.0.1; the clients are raw
// sockets speaking Modbus/TCP, so the figures are the server's, not a
// client library's.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>
#include <vector>

#include "gonio/base/clock.h"
#include "gonio/bus/modbus/modbus_server.h"

namespace gm = gonio::bus::modbus;
using Clock = std::chrono::steady_clock;

namespace {

gonio::bus::Measurement sample(std::uint32_t k) {
  gonio::bus::Measurement m;
  m.counter = k;
  m.sequence = k;
  m.t_capture_mono_ns = gonio::base::monotonicNs();
  m.t_result_mono_ns = m.t_capture_mono_ns;
  m.valid = true;
  m.status = gonio::bus::kStatusOk;
  m.angle_deg = 0.001 * k;
  return m;
}

int connectTo(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) std::abort();
  const int yes = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
  return fd;
}

// One FC 4 read of the axis-0 block; returns the counter register (u32 ABCD).
std::uint32_t readBlock(int fd, std::uint16_t tid) {
  const std::uint8_t rq[] = {static_cast<std::uint8_t>(tid >> 8),
                             static_cast<std::uint8_t>(tid),
                             0,
                             0,
                             0,
                             6,
                             1,
                             4,
                             0,
                             0,
                             0,
                             gm::reg::kUsed};
  if (::send(fd, rq, sizeof rq, MSG_NOSIGNAL) != sizeof rq) std::abort();
  std::uint8_t rsp[9 + 2 * gm::reg::kUsed];
  if (::recv(fd, rsp, sizeof rsp, MSG_WAITALL) != static_cast<ssize_t>(sizeof rsp)) std::abort();
  const std::uint8_t* r = rsp + 9 + 2 * gm::reg::kCounterU32;
  return (std::uint32_t{r[0]} << 24) | (std::uint32_t{r[1]} << 16) | (std::uint32_t{r[2]} << 8) |
         r[3];
}

struct Percentiles {
  double p50, p99, max;
};
Percentiles percentiles(std::vector<double> v) {
  if (v.empty()) return {0, 0, 0};
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v[v.size() * 99 / 100], v.back()};
}

// Clients polling flat out for `seconds`; returns per-request latencies (us).
std::vector<double> pollFlatOut(int port, int clients, double seconds) {
  std::vector<double> all;
  std::mutex mu;
  std::vector<std::thread> th;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  for (int c = 0; c < clients; ++c)
    th.emplace_back([&] {
      const int fd = connectTo(port);
      std::vector<double> lat;
      for (std::uint16_t tid = 0; Clock::now() < end; ++tid) {
        const auto t0 = Clock::now();
        readBlock(fd, tid);
        lat.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      }
      ::close(fd);
      std::lock_guard<std::mutex> l(mu);
      all.insert(all.end(), lat.begin(), lat.end());
    });
  for (auto& t : th) t.join();
  return all;
}

// update() timed call by call for `seconds`, paced at ~20 kHz (us per call).
std::vector<double> timeUpdates(gm::ModbusServer& server, double seconds) {
  std::vector<double> us;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  for (std::uint32_t k = 1; Clock::now() < end; ++k) {
    const auto m = sample(k);
    const auto t0 = Clock::now();
    server.update(m);
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    if ((k & 15) == 0) std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  return us;
}

// Raw cost of update(): a tight loop, mean only.
void printTightLoop(gm::ModbusServer& server) {
  constexpr int kN = 5000000;
  auto m = sample(1);
  const auto t0 = Clock::now();
  for (int k = 0; k < kN; ++k) {
    m.counter = static_cast<std::uint32_t>(k);
    server.update(m);
  }
  const double ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / kN;
  std::printf("update() tight loop, no clients: %.1f ns per call\n\n", ns);
}

// update() call by call while 0, 4 and 32 clients poll flat out.
void printUpdateWhilePolled(gm::ModbusServer& server, int port, double seconds) {
  std::printf("| update() while | calls | p50 us | p99 us | max us |\n|---|---|---|---|---|\n");
  for (int clients : {0, 4, 32}) {
    std::thread load;
    if (clients > 0) load = std::thread([&] { pollFlatOut(port, clients, seconds); });
    const auto us = timeUpdates(server, seconds);
    const auto p = percentiles(us);
    if (load.joinable()) load.join();
    std::printf("| %d clients poll flat out | %zu | %.2f | %.2f | %.1f |\n", clients, us.size(),
                p.p50, p.p99, p.max);
  }
}

// Request latency and throughput with 1, 8 and 32 clients polling flat out.
void printPollThroughput(int port, double seconds) {
  std::printf(
      "\n| clients polling flat out | requests/s | p50 us | p99 us | max us "
      "|\n|---|---|---|---|---|\n");
  for (int clients : {1, 8, 32}) {
    const auto lat = pollFlatOut(port, clients, seconds);
    const auto p = percentiles(lat);
    std::printf("| %d | %.0f | %.1f | %.1f | %.0f |\n", clients, lat.size() / seconds, p.p50, p.p99,
                p.max);
  }
}

// update() -> visible to a client polling every 1 ms.
void printVisibleLatency(gm::ModbusServer& server, int port, double seconds) {
  std::atomic<std::uint32_t> published{0};
  std::atomic<bool> done{false};
  std::vector<std::int64_t> t_publish(1 << 16, 0);
  std::thread writer([&] {
    for (std::uint32_t k = 1; k < t_publish.size() && !done.load(); ++k) {
      t_publish[k] = gonio::base::monotonicNs();
      server.update(sample(k));
      published = k;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  std::vector<double> seen_ms;
  const int fd = connectTo(port);
  std::uint32_t last = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  for (std::uint16_t tid = 0; Clock::now() < end; ++tid) {
    const std::uint32_t k = readBlock(fd, tid);
    const std::int64_t now = gonio::base::monotonicNs();
    if (k != last && k > 0 && k < t_publish.size()) seen_ms.push_back((now - t_publish[k]) / 1e6);
    last = k;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  done = true;
  writer.join();
  ::close(fd);
  const auto p = percentiles(seen_ms);
  std::printf(
      "\nupdate() -> seen by a client polling every 1 ms: %zu updates, p50 %.2f ms, p99 %.2f ms, "
      "max %.2f ms\n",
      seen_ms.size(), p.p50, p.p99, p.max);
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 2.0;
  gm::ModbusServerConfig cfg;
  cfg.tcp_port = 0;
  cfg.max_clients = 64;
  gm::ModbusServer server(cfg);
  if (!server.start()) {
    std::fprintf(stderr, "modbus_bench: %s\n", server.error().c_str());
    return 1;
  }
  const int port = server.boundPort();
  server.update(sample(0));
  printTightLoop(server);
  printUpdateWhilePolled(server, port, seconds);
  printPollThroughput(port, seconds);
  printVisibleLatency(server, port, seconds);
  server.stop();
  return 0;
}
