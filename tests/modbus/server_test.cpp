// ModbusServer against real clients on 127.0.0.1: libmodbus' own TCP client
// for the well-behaved side, raw sockets for the misbehaving ones. Every
// server listens on a free port the kernel picks (tcp_port = 0).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "gonio/base/clock.h"
#include "gonio/bus/modbus/modbus_server.h"

namespace gm = gonio::bus::modbus;
namespace reg = gm::reg;
using gm::WordOrder;
using Clock = std::chrono::steady_clock;

namespace {

gm::ModbusServerConfig tcpConfig() {
  gm::ModbusServerConfig c;
  c.tcp_port = 0;
  return c;
}

gonio::bus::Measurement sample(int axis, std::uint32_t k) {
  gonio::bus::Measurement m;
  m.axis = axis;
  m.sequence = 1000 + k;
  m.counter = k;
  m.t_capture_mono_ns = gonio::base::monotonicNs();
  m.t_capture_wall_ns = 1765000000000000000 + k;
  m.t_result_mono_ns = m.t_capture_mono_ns;
  m.valid = true;
  m.rate_valid = true;
  m.angle_deg = 10.0 * std::sin(0.01 * k) + axis;
  m.rate_deg_s = 0.1 * std::cos(0.01 * k);
  m.sigma_deg = 0.003;
  m.points = 48;
  m.status = gonio::bus::kStatusOk;
  return m;
}

struct ModbusClient {
  explicit ModbusClient(int port) {
    ctx = modbus_new_tcp("127.0.0.1", port);
    modbus_set_response_timeout(ctx, 2, 0);
    connected = modbus_connect(ctx) == 0;
  }
  ~ModbusClient() {
    modbus_close(ctx);
    modbus_free(ctx);
  }
  modbus_t* ctx;
  bool connected;
};

// A raw TCP connection to the server.
int rawConnect(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// True when the server closed the connection within timeout_ms.
bool closedByServer(int fd, int timeout_ms) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  char buf[512];
  while (Clock::now() < end) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 50) > 0) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) return true;
    }
  }
  return false;
}

}  // namespace

TEST(ModbusServer, InputAndHoldingRegistersReadBackWhatUpdateWasGiven) {
  auto cfg = tcpConfig();
  cfg.num_axes = 2;
  gm::ModbusServer server(cfg);
  ASSERT_TRUE(server.start()) << server.error();
  const auto m = sample(1, 77);
  server.update(m);
  ModbusClient c(server.boundPort());
  ASSERT_TRUE(c.connected);
  for (bool holding : {false, true}) {
    std::uint16_t r[reg::kUsed];
    const int n = holding ? modbus_read_registers(c.ctx, reg::kStride, reg::kUsed, r)
                          : modbus_read_input_registers(c.ctx, reg::kStride, reg::kUsed, r);
    ASSERT_EQ(n, reg::kUsed) << modbus_strerror(errno);
    EXPECT_EQ(gm::getF32(r + reg::kAngleF32, WordOrder::kHighFirst),
              static_cast<float>(m.angle_deg));
    EXPECT_EQ(static_cast<std::int32_t>(gm::getU32(r + reg::kAngleMilliI32, WordOrder::kHighFirst)),
              std::lround(m.angle_deg * 1000));
    EXPECT_EQ(gm::getF32(r + reg::kRateF32, WordOrder::kHighFirst),
              static_cast<float>(m.rate_deg_s));
    EXPECT_EQ(gm::getU32(r + reg::kCounterU32, WordOrder::kHighFirst), 77u);
    EXPECT_EQ(gm::getU64(r + reg::kSequenceU64, WordOrder::kHighFirst), 1077u);
    EXPECT_EQ(r[reg::kStatus], gonio::bus::kStatusOk);
    EXPECT_EQ(r[reg::kAxis], 1);
    EXPECT_LT(gm::getU32(r + reg::kAgeMsU32, WordOrder::kHighFirst), 100u);
  }
}

TEST(ModbusServer, CdabConfigSwapsTheWordsOfFloatsAndIntegers) {
  auto cfg = tcpConfig();
  cfg.word_order = "CDAB";
  gm::ModbusServer server(cfg);
  ASSERT_TRUE(server.start()) << server.error();
  auto m = sample(0, 5);
  m.angle_deg = -33.25;
  server.update(m);
  ModbusClient c(server.boundPort());
  std::uint16_t r[reg::kUsed];
  ASSERT_EQ(modbus_read_input_registers(c.ctx, 0, reg::kUsed, r), reg::kUsed);
  EXPECT_EQ(gm::getF32(r + reg::kAngleF32, WordOrder::kLowFirst), -33.25f);
  EXPECT_EQ(r[reg::kAngleF32], 0x0000);  // -33.25f = 0xC2050000: low word first
  EXPECT_EQ(r[reg::kAngleF32 + 1], 0xC205);
  EXPECT_EQ(static_cast<std::int32_t>(gm::getU32(r + reg::kAngleMilliI32, WordOrder::kLowFirst)),
            -33250);
}

TEST(ModbusServer, WritesBecomeCommandsAndShowInTheSettingsRegisters) {
  gm::ModbusServer server(tcpConfig());
  ASSERT_TRUE(server.start()) << server.error();
  ModbusClient c(server.boundPort());
  ASSERT_EQ(modbus_write_register(c.ctx, reg::kTareCommand, 1), 1);
  ASSERT_EQ(modbus_write_register(c.ctx, reg::kDirection, 0xFFFF), 1);
  std::uint16_t f[2];
  gm::putF32(f, 2.5f, WordOrder::kHighFirst);
  ASSERT_EQ(modbus_write_registers(c.ctx, reg::kTareOffsetF32, 2, f), 2);
  pollfd p{server.commandFd(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 1000), 1);
  const auto cmds = server.takeCommands();
  ASSERT_EQ(cmds.size(), 3u);
  EXPECT_EQ(cmds[0].kind, gm::CommandKind::kTare);
  EXPECT_EQ(cmds[1].kind, gm::CommandKind::kSetDirection);
  EXPECT_EQ(cmds[1].value, -1);
  EXPECT_EQ(cmds[2].kind, gm::CommandKind::kSetTareOffset);
  EXPECT_EQ(cmds[2].value, 2.5);
  EXPECT_EQ(::poll(&p, 1, 0), 0);  // drained
  std::uint16_t r[reg::kUsed];
  ASSERT_EQ(modbus_read_registers(c.ctx, 0, reg::kUsed, r), reg::kUsed);
  EXPECT_EQ(static_cast<std::int16_t>(r[reg::kDirection]), -1);
  EXPECT_EQ(gm::getF32(r + reg::kTareOffsetF32, WordOrder::kHighFirst), 2.5f);
  EXPECT_EQ(r[reg::kCommandsAccepted], 3);
  EXPECT_EQ(r[reg::kTareCommand], 0);
  server.setAxisSettings(0, {7.0, 1, false});  // what the daemon applied wins
  ASSERT_EQ(modbus_read_input_registers(c.ctx, 0, reg::kUsed, r), reg::kUsed);
  EXPECT_EQ(gm::getF32(r + reg::kTareOffsetF32, WordOrder::kHighFirst), 7.0f);
  EXPECT_EQ(r[reg::kDirection], 1);
  EXPECT_EQ(r[reg::kEnable], 0);
}

TEST(ModbusServer, WriteAndReadInOneRequestReadsTheNewSettings) {
  gm::ModbusServer server(tcpConfig());
  ASSERT_TRUE(server.start()) << server.error();
  ModbusClient c(server.boundPort());
  const std::uint16_t minus_one = 0xFFFF;
  std::uint16_t r[reg::kUsed];
  ASSERT_EQ(
      modbus_write_and_read_registers(c.ctx, reg::kDirection, 1, &minus_one, 0, reg::kUsed, r),
      reg::kUsed)
      << modbus_strerror(errno);
  EXPECT_EQ(r[reg::kDirection], 0xFFFF);
  EXPECT_EQ(r[reg::kCommandsAccepted], 1);
  const auto cmds = server.takeCommands();
  ASSERT_EQ(cmds.size(), 1u);
  EXPECT_EQ(cmds[0].kind, gm::CommandKind::kSetDirection);
  EXPECT_EQ(cmds[0].value, -1);
}

TEST(ModbusServer, BadRequestsGetExceptionsAndTheConnectionStays) {
  gm::ModbusServer server(tcpConfig());
  ASSERT_TRUE(server.start()) << server.error();
  ModbusClient c(server.boundPort());
  std::uint16_t r[4];
  EXPECT_EQ(modbus_read_input_registers(c.ctx, reg::kStride, 2, r), -1);  // beyond the map
  EXPECT_EQ(errno, EMBXILADD);
  EXPECT_EQ(modbus_write_register(c.ctx, reg::kAngleF32, 1), -1);  // read-only mirror
  EXPECT_EQ(errno, EMBXILADD);
  EXPECT_EQ(modbus_write_register(c.ctx, reg::kDirection, 5), -1);
  EXPECT_EQ(errno, EMBXILVAL);
  std::uint8_t bits[1];
  EXPECT_EQ(modbus_read_bits(c.ctx, 0, 1, bits), -1);  // no coils
  EXPECT_EQ(errno, EMBXILFUN);
  const auto t0 = Clock::now();
  EXPECT_EQ(modbus_read_registers(c.ctx, 0, 126, nullptr), -1);  // too many: rejected client-side
  std::uint8_t raw[] = {0x2B, 0x0E, 0x01, 0x00};                 // read device id: not served
  std::uint8_t rsp[MODBUS_TCP_MAX_ADU_LENGTH];
  std::uint8_t req[] = {0x00, 0x01, 0x00, 0x00, 0x00, 0x05, 0x01, raw[0], raw[1], raw[2], raw[3]};
  ASSERT_EQ(modbus_send_raw_request(c.ctx, req + 6, 5), 11);
  ASSERT_EQ(modbus_receive_confirmation(c.ctx, rsp), 9);  // MBAP + 0xAB + code
  EXPECT_EQ(rsp[7], 0x2B | 0x80);
  EXPECT_EQ(rsp[8], MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
  // No libmodbus flush-and-sleep on the server side: the exception is immediate.
  EXPECT_LT(Clock::now() - t0, std::chrono::milliseconds(400));
  EXPECT_TRUE(server.takeCommands().empty());
  EXPECT_EQ(modbus_read_input_registers(c.ctx, 0, 2, r), 2);  // still served
}

// Random PDUs in well-formed MBAP frames: every one gets an answer for its
// transaction (a normal response or an exception), in order, and the server
// goes on serving.
TEST(ModbusServer, RandomPdusAreAllAnsweredAndTheServerGoesOn) {
  gm::ModbusServer server(tcpConfig());
  ASSERT_TRUE(server.start()) << server.error();
  const int fd = rawConnect(server.boundPort());
  ASSERT_GE(fd, 0);
  std::mt19937 rng(42);
  const int kFunctions[] = {1, 2, 3, 4, 5, 6, 7, 8, 15, 16, 17, 20, 22, 23, 43, 0, 0x80, 0xFF};
  int answered = 0, exceptions = 0;
  for (int i = 0; i < 2000; ++i) {
    std::uint8_t f[260] = {};
    const int pdu_len = 1 + static_cast<int>(rng() % 20);
    f[0] = static_cast<std::uint8_t>(i >> 8);
    f[1] = static_cast<std::uint8_t>(i);
    f[5] = static_cast<std::uint8_t>(pdu_len + 1);
    f[6] = 1;
    f[7] = static_cast<std::uint8_t>(kFunctions[rng() % std::size(kFunctions)]);
    for (int k = 1; k < pdu_len; ++k)
      f[7 + k] = static_cast<std::uint8_t>(rng() % 4 == 0 ? rng() : rng() % 80);
    ASSERT_EQ(::send(fd, f, 7 + pdu_len, MSG_NOSIGNAL), 7 + pdu_len);
    std::uint8_t h[7];
    ASSERT_EQ(::recv(fd, h, 7, MSG_WAITALL), 7) << "no answer to request " << i;
    const int len = (h[4] << 8) | h[5];
    std::uint8_t body[260];
    ASSERT_EQ(::recv(fd, body, len - 1, MSG_WAITALL), len - 1);
    EXPECT_EQ((h[0] << 8) | h[1], i & 0xFFFF);
    ASSERT_EQ(body[0] & 0x7F, f[7] & 0x7F);
    ++answered;
    if (body[0] & 0x80) ++exceptions;
  }
  ::close(fd);
  std::printf("%d random requests answered, %d with an exception\n", answered, exceptions);
  EXPECT_GT(exceptions, 1000);
  ModbusClient c(server.boundPort());
  std::uint16_t r[2];
  EXPECT_EQ(modbus_read_input_registers(c.ctx, 0, 2, r), 2);
}

TEST(ModbusServer, AgeGrowsAfterUpdatesStopAndTheAxisTurnsStale) {
  auto cfg = tcpConfig();
  cfg.stale_timeout_ms = 100;
  gm::ModbusServer server(cfg);
  ASSERT_TRUE(server.start()) << server.error();
  server.update(sample(0, 1));
  ModbusClient c(server.boundPort());
  std::uint16_t r[reg::kUsed];
  ASSERT_EQ(modbus_read_input_registers(c.ctx, 0, reg::kUsed, r), reg::kUsed);
  const std::uint32_t age0 = gm::getU32(r + reg::kAgeMsU32, WordOrder::kHighFirst);
  EXPECT_EQ(r[reg::kStale], 0);
  EXPECT_EQ(r[reg::kStatus], gonio::bus::kStatusOk);
  std::this_thread::sleep_for(std::chrono::milliseconds(250));  // the camera "stalls"
  ASSERT_EQ(modbus_read_input_registers(c.ctx, 0, reg::kUsed, r), reg::kUsed);
  const std::uint32_t age1 = gm::getU32(r + reg::kAgeMsU32, WordOrder::kHighFirst);
  EXPECT_GE(age1, age0 + 240);
  EXPECT_EQ(r[reg::kStale], 1);
  EXPECT_EQ(r[reg::kValid], 0);
  EXPECT_EQ(r[reg::kStatus], gonio::bus::kStatusStale);
  // The daemon's own status bits come through as published.
  auto m = sample(0, 2);
  m.valid = false;
  m.status = gonio::bus::kStatusNoTarget | gonio::bus::kStatusCameraFault;
  server.update(m);
  ASSERT_EQ(modbus_read_input_registers(c.ctx, 0, reg::kUsed, r), reg::kUsed);
  EXPECT_EQ(r[reg::kStatus], gonio::bus::kStatusNoTarget | gonio::bus::kStatusCameraFault);
  EXPECT_EQ(r[reg::kStale], 0);
}

TEST(ModbusServer, FiftyClientsAtOnceAreAllServed) {
  auto cfg = tcpConfig();
  cfg.max_clients = 64;
  gm::ModbusServer server(cfg);
  ASSERT_TRUE(server.start()) << server.error();
  server.update(sample(0, 3));
  std::atomic<int> ok{0};
  std::vector<std::thread> th;
  for (int i = 0; i < 50; ++i)
    th.emplace_back([&] {
      ModbusClient c(server.boundPort());
      std::uint16_t r[reg::kUsed];
      if (c.connected && modbus_read_input_registers(c.ctx, 0, reg::kUsed, r) == reg::kUsed &&
          gm::getU32(r + reg::kCounterU32, WordOrder::kHighFirst) == 3u)
        ++ok;
    });
  for (auto& t : th) t.join();
  EXPECT_EQ(ok.load(), 50);
}

TEST(ModbusServer, ConnectionsOverMaxClientsAreClosedAndTheOthersServed) {
  auto cfg = tcpConfig();
  cfg.max_clients = 4;
  gm::ModbusServer server(cfg);
  ASSERT_TRUE(server.start()) << server.error();
  ModbusClient good(server.boundPort());
  std::uint16_t r[2];
  ASSERT_EQ(modbus_read_input_registers(good.ctx, 0, 2, r), 2);
  std::vector<int> fds;
  for (int i = 0; i < 50; ++i) fds.push_back(rawConnect(server.boundPort()));
  int closed = 0;
  for (int fd : fds) closed += fd < 0 || closedByServer(fd, 300) ? 1 : 0;
  EXPECT_EQ(closed, 50 - 3);
  EXPECT_EQ(modbus_read_input_registers(good.ctx, 0, 2, r), 2);
  for (int fd : fds)
    if (fd >= 0) ::close(fd);
  EXPECT_EQ(server.stats().connections_refused, 47u);
}

// Idle connections filling max_clients cannot lock a poller out: the one
// silent longest (for at least 1 s) gives its place, the others stay.
TEST(ModbusServer, ANewClientTakesThePlaceOfTheLongestIdleOne) {
  auto cfg = tcpConfig();
  cfg.max_clients = 4;
  gm::ModbusServer server(cfg);
  ASSERT_TRUE(server.start()) << server.error();
  std::vector<int> idle;
  for (int i = 0; i < 4; ++i) {
    idle.push_back(rawConnect(server.boundPort()));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the first is the idlest
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  const auto t0 = std::chrono::steady_clock::now();
  ModbusClient poller(server.boundPort());
  std::uint16_t r[2];
  ASSERT_EQ(modbus_read_input_registers(poller.ctx, 0, 2, r), 2) << modbus_strerror(errno);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  EXPECT_TRUE(closedByServer(idle[0], 300)) << "the longest idle client was not the one closed";
  for (size_t i = 1; i < idle.size(); ++i) EXPECT_FALSE(closedByServer(idle[i], 50)) << i;
  EXPECT_EQ(server.stats().clients_evicted, 1u);
  EXPECT_EQ(server.stats().connections_refused, 0u);
  for (int fd : idle) ::close(fd);
}

TEST(ModbusServer, HalfRequestAndIdleClientsAreClosedAfterTheirTimeouts) {
  auto cfg = tcpConfig();
  cfg.request_timeout_ms = 200;
  cfg.idle_timeout_ms = 400;
  gm::ModbusServer server(cfg);
  ASSERT_TRUE(server.start()) << server.error();
  const int half = rawConnect(server.boundPort());
  const std::uint8_t part[] = {0x00, 0x01, 0x00, 0x00, 0x00};
  ASSERT_EQ(::send(half, part, sizeof part, 0), 5);
  const int idle = rawConnect(server.boundPort());
  const auto t0 = Clock::now();
  EXPECT_TRUE(closedByServer(half, 1000));
  EXPECT_LT(Clock::now() - t0, std::chrono::milliseconds(600));
  EXPECT_TRUE(closedByServer(idle, 1500));
  ::close(half);
  ::close(idle);
  const auto s = server.stats();
  EXPECT_EQ(s.clients_dropped, 1u);
  EXPECT_EQ(s.clients_idle_closed, 1u);
}

TEST(ModbusServer, FullCommandQueueAnswersServerBusyAndAppliesNothing) {
  gm::ModbusServer server(tcpConfig());
  ASSERT_TRUE(server.start()) << server.error();
  ModbusClient c(server.boundPort());
  for (std::size_t i = 0; i < gm::ModbusServer::kCommandQueueDepth; ++i)
    ASSERT_EQ(modbus_write_register(c.ctx, reg::kEnable, 1), 1);
  EXPECT_EQ(modbus_write_register(c.ctx, reg::kEnable, 0), -1);
  EXPECT_EQ(errno, EMBXSBUSY);
  std::uint16_t r[reg::kUsed];
  ASSERT_EQ(modbus_read_registers(c.ctx, 0, reg::kUsed, r), reg::kUsed);
  EXPECT_EQ(r[reg::kEnable], 1);
  EXPECT_EQ(server.takeCommands().size(), gm::ModbusServer::kCommandQueueDepth);
  EXPECT_EQ(modbus_write_register(c.ctx, reg::kEnable, 0), 1);
}

TEST(ModbusServer, PortInUseIsAnErrorNamingTheAddress) {
  gm::ModbusServer a(tcpConfig());
  ASSERT_TRUE(a.start());
  auto cfg = tcpConfig();
  cfg.tcp_port = a.boundPort();
  gm::ModbusServer b(cfg);
  EXPECT_FALSE(b.start());
  EXPECT_NE(b.error().find("127.0.0.1:" + std::to_string(a.boundPort())), std::string::npos)
      << b.error();
}

namespace {

// The misbehaving clients of the abuse test, each in a loop until `done`.

// Connects, sends 1 KiB of random bytes and waits for the server to hang up.
void sendGarbage(int port, const std::atomic<bool>& done) {
  std::mt19937 rng(1);
  std::uint8_t junk[1024];
  while (!done.load()) {
    const int fd = rawConnect(port);
    for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
    if (fd >= 0) {
      [[maybe_unused]] ssize_t n = ::send(fd, junk, sizeof junk, MSG_NOSIGNAL);
      closedByServer(fd, 200);
      ::close(fd);
    }
  }
}

// Eight connections that send half a request, then silence.
void sendHalfRequests(int port, const std::atomic<bool>& done) {
  const std::uint8_t part[] = {0x00, 0x07, 0x00, 0x00, 0x00, 0x06, 0x01, 0x04};
  while (!done.load()) {
    std::vector<int> fds;
    for (int i = 0; i < 8; ++i) {
      const int fd = rawConnect(port);
      if (fd < 0) continue;
      [[maybe_unused]] ssize_t n = ::send(fd, part, sizeof part, MSG_NOSIGNAL);
      fds.push_back(fd);
    }
    for (int fd : fds) {
      closedByServer(fd, 400);
      ::close(fd);
    }
  }
}

// Asks again and again with a small receive buffer and never reads the answers.
void askAndNeverRead(int port, const std::atomic<bool>& done) {
  const std::uint8_t rq[] = {0x00, 0x01, 0x00, 0x00, 0x00, 0x06,
                             0x01, 0x04, 0x00, 0x00, 0x00, 0x7D};
  while (!done.load()) {
    const int fd = rawConnect(port);
    if (fd < 0) continue;
    const int small = 4096;
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    while (!done.load()) {
      pollfd p{fd, POLLOUT, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      if (p.revents & (POLLERR | POLLHUP)) break;
      if (::send(fd, rq, sizeof rq, MSG_NOSIGNAL | MSG_DONTWAIT) < 0 && errno != EAGAIN) break;
    }
    ::close(fd);
  }
}

// The measure thread: publishes at about 2 kHz (4x the 500 fps goal) until
// `done`, timing every update() (us).
void publishTimed(gm::ModbusServer& server, const std::atomic<bool>& done,
                  std::vector<double>* update_us) {
  for (std::uint32_t k = 1; !done.load(); ++k) {
    const auto m = sample(0, k);
    const auto t0 = Clock::now();
    server.update(m);
    update_us->push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

struct GoodClientRun {
  std::vector<double> lat_ms;  // per read
  std::uint32_t last_counter = 0;
  int failures = 0;
};

// The well-behaved client polls for 3 s, checking that every read shows one
// consistent measurement and that the counter never goes back.
GoodClientRun pollWellBehaved(ModbusClient& good) {
  GoodClientRun run;
  const auto end = Clock::now() + std::chrono::seconds(3);
  while (Clock::now() < end) {
    std::uint16_t r[reg::kUsed];
    const auto t0 = Clock::now();
    const int n = modbus_read_input_registers(good.ctx, 0, reg::kUsed, r);
    run.lat_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    if (n != reg::kUsed) {
      ++run.failures;
      continue;
    }
    const std::uint32_t counter = gm::getU32(r + reg::kCounterU32, WordOrder::kHighFirst);
    EXPECT_GE(counter, run.last_counter);
    if (counter == 0) continue;  // before the first update()
    // One consistent measurement, never parts of two (the seqlock).
    const auto expect = sample(0, counter);
    EXPECT_EQ(gm::getU64(r + reg::kSequenceU64, WordOrder::kHighFirst), expect.sequence);
    EXPECT_EQ(gm::getF32(r + reg::kAngleF32, WordOrder::kHighFirst),
              static_cast<float>(expect.angle_deg));
    EXPECT_EQ(gm::getF32(r + reg::kRateF32, WordOrder::kHighFirst),
              static_cast<float>(expect.rate_deg_s));
    run.last_counter = counter;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return run;
}

// Prints the figures of the abuse test (sorts both latency lists).
void printAbuseFigures(std::vector<double>& lat_ms, std::vector<double>& update_us,
                       const gm::ModbusServerStats& s) {
  std::sort(lat_ms.begin(), lat_ms.end());
  std::printf("well-behaved client: %zu reads, p50 %.3f ms, p99 %.3f ms, max %.3f ms\n",
              lat_ms.size(), lat_ms[lat_ms.size() / 2], lat_ms[lat_ms.size() * 99 / 100],
              lat_ms.back());
  std::sort(update_us.begin(), update_us.end());
  std::printf("update(): %zu calls, p50 %.2f us, p99 %.2f us, max %.1f us\n", update_us.size(),
              update_us[update_us.size() / 2], update_us[update_us.size() * 99 / 100],
              update_us.back());
  std::printf("server: accepted %llu, refused %llu, dropped %llu, requests %llu, exceptions %llu\n",
              static_cast<unsigned long long>(s.connections_accepted),
              static_cast<unsigned long long>(s.connections_refused),
              static_cast<unsigned long long>(s.clients_dropped),
              static_cast<unsigned long long>(s.requests),
              static_cast<unsigned long long>(s.exceptions));
}

}  // namespace

// The abuse test: garbage senders, half requests, clients that never read
// their answers and a burst of 50 idle connections, all at once, while a
// well-behaved libmodbus client polls and a "measure thread" calls update()
// as fast as it can. The figures are printed; the bounds are loose because
// the machine is shared (speed goals live in bench/modbus_bench).
TEST(ModbusServer, MisbehavingClientsNeitherStallOthersNorBlockUpdate) {
  auto cfg = tcpConfig();
  cfg.max_clients = 64;
  cfg.request_timeout_ms = 200;
  gm::ModbusServer server(cfg);
  ASSERT_TRUE(server.start()) << server.error();
  const int port = server.boundPort();
  std::atomic<bool> done{false};

  std::vector<double> update_us;
  update_us.reserve(20000);
  std::thread measure([&] { publishTimed(server, done, &update_us); });
  std::vector<std::thread> abusers;
  abusers.emplace_back([&] { sendGarbage(port, done); });
  abusers.emplace_back([&] { sendHalfRequests(port, done); });
  abusers.emplace_back([&] { askAndNeverRead(port, done); });
  std::vector<int> burst;
  abusers.emplace_back([&] {  // 50 connections at once that stay idle
    for (int i = 0; i < 50; ++i) burst.push_back(rawConnect(port));
  });

  ModbusClient good(port);
  ASSERT_TRUE(good.connected);
  GoodClientRun run = pollWellBehaved(good);
  done = true;
  measure.join();
  for (auto& t : abusers) t.join();
  for (int fd : burst)
    if (fd >= 0) ::close(fd);

  const auto s = server.stats();
  printAbuseFigures(run.lat_ms, update_us, s);
  EXPECT_EQ(run.failures, 0);
  EXPECT_GT(run.last_counter, 0u);
  EXPECT_LT(run.lat_ms.back(), 250.0);
  EXPECT_LT(update_us.back(), 50000.0);  // 50 ms: only preemption, never a lock or I/O
  EXPECT_GT(s.clients_dropped, 2u);
}
