// SocketCanTransport against a real kernel CAN stack (vcan0). Needs CAN in
// the kernel, so ctest runs it inside a QEMU VM (run_in_vm.sh); run directly
// on a host without vcan0 it exits 77 (skipped) with the reason.
// The tests change vcan0 (qdisc, down/up, re-create) and so need root; they
// run in order in one process (one VM boot).
#include "gonio/bus/can/socketcan.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "gonio/base/clock.h"
#include "gonio/bus/can/candump_log.h"
#include "gonio/bus/can/encoder.h"

extern char** environ;

namespace gonio::bus::can {
namespace {

constexpr const char* kIf = "vcan0";

int sh(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// A plain raw socket on vcan0: the independent reader / injector.
class RawSocket {
 public:
  RawSocket() {
    fd_ = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(if_nametoindex(kIf));
    bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  }
  ~RawSocket() { close(fd_); }
  bool send(canid_t id, std::vector<std::uint8_t> data) {
    can_frame f{};
    f.can_id = id;
    f.len = static_cast<std::uint8_t>(data.size());
    std::memcpy(f.data, data.data(), data.size());
    return ::write(fd_, &f, sizeof f) == static_cast<ssize_t>(sizeof f);
  }
  // Next frame within timeout_ms, or false.
  bool recv(can_frame* f, int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) != 1) return false;
    return ::read(fd_, f, sizeof *f) == static_cast<ssize_t>(sizeof *f);
  }

 private:
  int fd_ = -1;
};

// A child process with its stdout on a pipe.
struct Child {
  pid_t pid = -1;
  int out = -1;
  std::string buffer;
  explicit Child(std::vector<std::string> argv) {
    int p[2];
    if (pipe2(p, O_CLOEXEC) != 0) return;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, p[1], 1);
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    if (posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    close(p[1]);
    out = p[0];
  }
  ~Child() {
    if (pid > 0) {
      kill(pid, SIGTERM);
      waitpid(pid, nullptr, 0);
    }
    if (out >= 0) close(out);
  }
  // Reads until a line containing `needle` arrives (true) or timeout.
  bool waitFor(const std::string& needle, int timeout_ms) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (buffer.find(needle) == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                            end - std::chrono::steady_clock::now())
                            .count();
      if (left <= 0) return false;
      pollfd p{out, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left)) != 1) return false;
      char b[4096];
      const ssize_t n = read(out, b, sizeof b);
      if (n <= 0) return false;
      buffer.append(b, n);
    }
    return true;
  }
};

std::unique_ptr<SocketCanTransport> openVcan(SocketCanConfig c = {}) {
  c.interface = kIf;
  std::string err;
  auto t = SocketCanTransport::open(c, &err);
  EXPECT_TRUE(t) << err;
  return t;
}

Measurement sample(int i) {
  Measurement m;
  m.counter = static_cast<std::uint32_t>(i);
  m.valid = true;
  m.rate_valid = true;
  m.status = kStatusOk;
  m.angle_deg = -30.0 + 1.2345 * i;
  m.rate_deg_s = 0.5 * i;
  m.sigma_deg = 0.001;
  m.points = 48;
  m.t_capture_wall_ns = base::realtimeNs();
  m.t_capture_mono_ns = 1000;
  m.t_result_mono_ns = 1000 + 1'500'000;
  return m;
}

// The "ID#DATA" part of a candump -L line.
std::string idData(const CanFrame& f) {
  std::string line = CandumpLogWriter::formatLine(f, 0, "x");
  return line.substr(line.find(' ', line.find(')') + 2) + 1, std::string::npos);
}

TEST(SocketCan, OpenNamesAMissingInterface) {
  SocketCanConfig c;
  c.interface = "gonio-nosuch";
  std::string err;
  EXPECT_EQ(SocketCanTransport::open(c, &err), nullptr);
  EXPECT_NE(err.find("gonio-nosuch: no such interface"), std::string::npos) << err;
}

TEST(SocketCan, FramesReachCandump) {
  auto t = openVcan();
  ASSERT_TRUE(t);
  EXPECT_EQ(t->state(), BusState::kActive);
  Child candump({"candump", "-L", kIf});
  ASSERT_GT(candump.pid, 0);
  // candump is ready when it shows a sync frame we keep sending.
  CanFrame sync;
  sync.id = 0x7F0;
  bool ready = false;
  for (int i = 0; i < 100 && !ready; ++i) {
    t->write(sync);
    ready = candump.waitFor("7F0#", 100);
  }
  ASSERT_TRUE(ready) << "candump never showed the sync frame";

  const CanEncoder enc(CanEncoderConfig{});
  std::vector<std::string> sent;
  for (int i = 0; i < 5; ++i)
    for (const CanFrame& f : enc.encode(sample(i))) {
      ASSERT_EQ(t->write(f), WriteResult::kOk) << t->error();
      sent.push_back(idData(f));
    }
  CanFrame end;
  end.id = 0x7F1;
  t->write(end);
  ASSERT_TRUE(candump.waitFor("7F1#", 10000)) << candump.buffer;
  std::string from = candump.buffer.substr(candump.buffer.rfind("7F0#"));
  std::vector<std::string> seen;
  std::size_t pos = 0;
  while ((pos = from.find(std::string(" ") + kIf + " ", pos)) != std::string::npos) {
    pos += std::strlen(kIf) + 2;
    std::string rest = from.substr(pos, from.find('\n', pos) - pos + 1);
    if (rest.rfind("7F", 0) != 0) seen.push_back(rest);
  }
  EXPECT_EQ(seen, sent) << candump.buffer;
  EXPECT_EQ(t->counters().frames_dropped, 0u);
  EXPECT_GE(t->counters().frames_written, 16u);
}

TEST(SocketCan, ExtendedIdsGoOutAsExtended) {
  auto t = openVcan();
  ASSERT_TRUE(t);
  RawSocket reader;
  CanEncoderConfig ec;
  ec.extended_ids = true;
  ec.base_id = 0x18FF1000;
  const CanFrames frames = CanEncoder(ec).encode(sample(1));
  for (const CanFrame& f : frames) ASSERT_EQ(t->write(f), WriteResult::kOk);
  for (const CanFrame& f : frames) {
    can_frame got{};
    ASSERT_TRUE(reader.recv(&got, 5000));
    EXPECT_EQ(got.can_id, f.id | CAN_EFF_FLAG);
    EXPECT_EQ(got.len, 8);
    EXPECT_EQ(0, std::memcmp(got.data, f.data.data(), 8));
  }
}

TEST(SocketCan, CommandFromCansendArrivesWithKernelTimestamp) {
  CanEncoderConfig ec;
  ec.axis_count = 2;
  const CanEncoder enc(ec);
  SocketCanConfig sc;
  sc.rx_ids = enc.commandIds();
  auto t = openVcan(sc);
  ASSERT_TRUE(t);
  ASSERT_GE(t->receiveFd(), 0);
  const std::int64_t before = base::realtimeNs();
  // A frame outside the filter first, then a tare of axis 1 to 12.5 deg.
  ASSERT_EQ(sh("cansend vcan0 123#1122 && cansend vcan0 138#01FE48E80100"), 0);
  const std::int64_t after = base::realtimeNs();
  pollfd p{t->receiveFd(), POLLIN, 0};
  ASSERT_EQ(poll(&p, 1, 5000), 1) << "no command frame received";
  auto rx = t->receive();
  ASSERT_TRUE(rx);
  EXPECT_EQ(rx->frame.id, 0x138u);
  EXPECT_TRUE(rx->kernel_timestamp);
  EXPECT_GE(rx->t_rx_wall_ns, before);
  EXPECT_LE(rx->t_rx_wall_ns, after);
  auto cmd = enc.decodeCommand(rx->frame);
  ASSERT_TRUE(cmd);
  EXPECT_EQ(cmd->axis, 1);
  EXPECT_EQ(cmd->code, CanCommand::Code::kTare);
  EXPECT_NEAR(cmd->reference_deg, 12.5, 1e-9);
  EXPECT_FALSE(t->receive()) << "the frame outside the filter must not arrive";
  EXPECT_EQ(t->counters().frames_received, 1u);
  std::printf("command 138#01FE48E80100 received %.3f ms after cansend started, kernel timestamp\n",
              (rx->t_rx_wall_ns - before) / 1e6);
}

TEST(SocketCan, ReceiveQueueOverflowIsCounted) {
  SocketCanConfig sc;
  sc.rx_ids = {0x128};
  auto t = openVcan(sc);
  ASSERT_TRUE(t);
  RawSocket flooder;
  // Far more than the default receive buffer holds while nobody reads.
  for (int i = 0; i < 3000; ++i) ASSERT_TRUE(flooder.send(0x128, {0x01, 0xFE}));
  int received = 0;
  while (t->receive()) ++received;
  EXPECT_GT(received, 0);
  EXPECT_LT(received, 3000);
  // The kernel reports its drop count with the next frame queued after them.
  ASSERT_TRUE(flooder.send(0x128, {0x01, 0xFE}));
  pollfd p{t->receiveFd(), POLLIN, 0};
  ASSERT_EQ(poll(&p, 1, 5000), 1);
  ASSERT_TRUE(t->receive());
  EXPECT_EQ(t->counters().rx_overflows + received, 3000u)
      << "every frame is either received or counted as dropped by the kernel";
  std::printf("receive queue: %d received, %llu counted as kernel drops\n", received,
              static_cast<unsigned long long>(t->counters().rx_overflows));
}

TEST(SocketCan, ErrorFramesDriveBusOffAndRecovery) {
  SocketCanConfig sc;
  sc.probe_interval_ms = 60000;  // recovery here only through the kernel's RESTARTED frame
  auto t = openVcan(sc);
  ASSERT_TRUE(t);
  RawSocket injector;
  // vcan passes error frames written by a raw socket, as a controller driver would raise them.
  if (!injector.send(CAN_ERR_FLAG | CAN_ERR_CRTL, {0, CAN_ERR_CRTL_TX_PASSIVE, 0, 0, 0, 0, 0, 0}))
    GTEST_SKIP() << "this kernel refuses to send error frames on vcan";
  pollfd p{t->receiveFd(), POLLIN, 0};
  ASSERT_EQ(poll(&p, 1, 5000), 1);
  EXPECT_FALSE(t->receive());  // error frames are consumed, not returned
  EXPECT_EQ(t->state(), BusState::kErrorPassive);

  ASSERT_TRUE(injector.send(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_EQ(poll(&p, 1, 5000), 1);
  t->receive();
  EXPECT_EQ(t->state(), BusState::kBusOff);
  EXPECT_EQ(t->counters().bus_off_events, 1u);
  CanFrame f;
  f.id = 0x120;
  f.dlc = 8;
  EXPECT_EQ(t->write(f), WriteResult::kDropped);  // no stale frame queued during bus-off
  EXPECT_EQ(t->counters().frames_dropped, 1u);
  // A second bus-off frame while off is not a new event.
  ASSERT_TRUE(injector.send(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_EQ(poll(&p, 1, 5000), 1);
  t->receive();
  EXPECT_EQ(t->counters().bus_off_events, 1u);

  ASSERT_TRUE(injector.send(CAN_ERR_FLAG | CAN_ERR_RESTARTED, {0, 0, 0, 0, 0, 0, 0, 0}));
  ASSERT_EQ(poll(&p, 1, 5000), 1);
  t->receive();
  EXPECT_EQ(t->state(), BusState::kActive);
  EXPECT_EQ(t->write(f), WriteResult::kOk);
  EXPECT_EQ(t->counters().error_frames, 4u);
}

TEST(SocketCan, BusOffWithoutRestartFrameRecoversByProbe) {
  SocketCanConfig sc;
  sc.probe_interval_ms = 50;
  auto t = openVcan(sc);
  ASSERT_TRUE(t);
  RawSocket injector;
  if (!injector.send(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}))
    GTEST_SKIP() << "this kernel refuses to send error frames on vcan";
  pollfd p{t->receiveFd(), POLLIN, 0};
  ASSERT_EQ(poll(&p, 1, 5000), 1);
  t->receive();
  ASSERT_EQ(t->state(), BusState::kBusOff);
  CanFrame f;
  f.id = 0x120;
  EXPECT_EQ(t->write(f), WriteResult::kDropped);
  poll(nullptr, 0, 80);  // past the probe interval
  EXPECT_EQ(t->write(f), WriteResult::kOk) << "vcan0 is up and running: the probe must recover";
  EXPECT_EQ(t->state(), BusState::kActive);
}

double last_burst_us = 0;  // wall time of the last writeBurst()

// Writes `n` frames, returns the longest single write() in microseconds
// (and the median in *median_us).
double writeBurst(SocketCanTransport& t, int n, std::vector<WriteResult>* results,
                  double* median_us) {
  std::vector<double> times;
  const auto start = std::chrono::steady_clock::now();
  CanFrame f;
  f.id = 0x120;
  f.dlc = 8;
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    results->push_back(t.write(f));
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    times.push_back(us);
  }
  last_burst_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  std::sort(times.begin(), times.end());
  *median_us = times[times.size() / 2];
  return times.back();
}

// Bounds for write() in the VM. The budget is 1 ms; a software-emulated CPU
// (~20x slower) on a loaded host takes tens of ms the first time it runs a
// kernel path (TCG translates it: the first drop, the first ppoll) and
// overshoots timers,
// so the checks separate "returns after the budget" from "blocks" (netem/tbf
// would hold a blocking write for seconds), and the printout shows the figures.
constexpr double kPromptMedianUs = 10000;
constexpr double kPromptUs = 250000;

TEST(SocketCan, FullInterfaceQueueDropsAndCountsWithoutBlocking) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root for tc";
  // netem holds the first frame for 5 s and queues no more: every further
  // frame is refused by the qdisc, which the kernel reports as ENOBUFS, as a
  // real controller's full transmit queue does.
  if (sh("tc qdisc replace dev vcan0 root netem delay 5s limit 1") != 0)
    GTEST_SKIP() << "tc/netem not available";
  auto t = openVcan();
  ASSERT_TRUE(t);
  std::vector<WriteResult> r;
  double median_us = 0;
  const double worst_us = writeBurst(*t, 30, &r, &median_us);
  const double burst_us = last_burst_us;
  // A write after a pause longer than the budget may wait again.
  const std::uint64_t retries_in_burst = t->counters().write_retries;
  poll(nullptr, 0, 5);
  CanFrame f;
  f.id = 0x120;
  EXPECT_EQ(t->write(f), WriteResult::kDropped);
  EXPECT_GT(t->counters().write_retries, retries_in_burst);
  sh("tc qdisc del dev vcan0 root");
  EXPECT_EQ(r[0], WriteResult::kOk);
  EXPECT_EQ(std::count(r.begin(), r.end(), WriteResult::kDropped), 29);
  EXPECT_EQ(t->counters().frames_dropped, 30u);
  EXPECT_EQ(t->counters().frames_written, 1u);
  EXPECT_EQ(t->counters().write_errors, 0u);
  // The first drop spends the budget on retries; the frames right behind it
  // try once (the burst stalls the caller ~1 ms in total, not 1 ms per frame).
  EXPECT_GE(retries_in_burst, 1u);
  EXPECT_LE(retries_in_burst, 3u * 4u) << "retries only after a pause of the budget";
  EXPECT_NE(t->error().find("No buffer space available"), std::string::npos) << t->error();
  EXPECT_LT(median_us, kPromptMedianUs);
  EXPECT_LT(worst_us, kPromptUs);
  std::printf(
      "ENOBUFS: 29/30 dropped, %llu retries, write() median %.0f us, slowest %.0f us, "
      "all 30 %.0f us (budget 1000 us; emulated CPU)\n",
      static_cast<unsigned long long>(retries_in_burst), median_us, worst_us, burst_us);
}

TEST(SocketCan, FullSocketBufferDropsAndCountsWithoutBlocking) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root for tc";
  // A token bucket at 1 kbit/s holds the frames queued (netem would orphan
  // them); they stay charged to our small send buffer, so it fills and the
  // non-blocking socket says EAGAIN.
  if (sh("tc qdisc replace dev vcan0 root tbf rate 1kbit burst 64 limit 100000") != 0)
    GTEST_SKIP() << "tc/tbf not available";
  SocketCanConfig sc;
  sc.sndbuf_bytes = 1;  // the kernel rounds up to its minimum (a few frames)
  auto t = openVcan(sc);
  ASSERT_TRUE(t);
  std::vector<WriteResult> r;
  double median_us = 0;
  const double worst_us = writeBurst(*t, 400, &r, &median_us);
  sh("tc qdisc del dev vcan0 root");
  const auto ok = std::count(r.begin(), r.end(), WriteResult::kOk);
  const auto dropped = std::count(r.begin(), r.end(), WriteResult::kDropped);
  EXPECT_GT(ok, 0);
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(ok + dropped, 400);
  // 400 x the 1 ms budget would be >= 0.39 s; the burst gives up after ~1 ms in total.
  EXPECT_LT(last_burst_us, 300000);
  EXPECT_EQ(t->counters().frames_dropped, static_cast<std::uint64_t>(dropped));
  EXPECT_NE(t->error().find("Resource temporarily unavailable"), std::string::npos) << t->error();
  EXPECT_LT(median_us, kPromptMedianUs);
  EXPECT_LT(worst_us, kPromptUs);
  std::printf(
      "EAGAIN: %ld sent, %ld dropped, write() median %.0f us, slowest %.0f us, "
      "all 400 %.0f us (budget 1000 us; emulated CPU)\n",
      static_cast<long>(ok), static_cast<long>(dropped), median_us, worst_us, last_burst_us);
}

TEST(SocketCan, InterfaceDownIsReportedAndRecovered) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root for ip link";
  SocketCanConfig sc;
  sc.probe_interval_ms = 50;
  auto t = openVcan(sc);
  ASSERT_TRUE(t);
  CanFrame f;
  f.id = 0x120;
  ASSERT_EQ(t->write(f), WriteResult::kOk);
  ASSERT_EQ(sh("ip link set vcan0 down"), 0);
  EXPECT_EQ(t->write(f), WriteResult::kDropped);
  EXPECT_EQ(t->state(), BusState::kDown);
  EXPECT_NE(t->error().find("down"), std::string::npos) << t->error();
  ASSERT_EQ(sh("ip link set vcan0 up"), 0);
  poll(nullptr, 0, 80);
  EXPECT_EQ(t->write(f), WriteResult::kOk) << t->error();
  EXPECT_EQ(t->state(), BusState::kActive);

  // A bounce between two writes leaves a stale ENETDOWN on the socket: the
  // frame must still go out, not be dropped for a probe interval.
  ASSERT_EQ(sh("ip link set vcan0 down && ip link set vcan0 up"), 0);
  EXPECT_EQ(t->write(f), WriteResult::kOk) << t->error();
  EXPECT_EQ(t->state(), BusState::kActive);

  // The device goes away and comes back (a USB adapter re-plugged): re-open by name.
  ASSERT_EQ(sh("ip link del vcan0"), 0);
  EXPECT_EQ(t->write(f), WriteResult::kDropped);
  EXPECT_EQ(t->state(), BusState::kDown);
  ASSERT_EQ(sh("ip link add dev vcan0 type vcan && ip link set vcan0 up"), 0);
  poll(nullptr, 0, 80);
  EXPECT_EQ(t->write(f), WriteResult::kOk) << t->error();
  EXPECT_EQ(t->state(), BusState::kActive);
  EXPECT_EQ(t->counters().reopens, 1u);
  RawSocket reader;  // and the re-opened socket really sends on the new device
  ASSERT_EQ(t->write(f), WriteResult::kOk);
  can_frame got{};
  EXPECT_TRUE(reader.recv(&got, 5000));
  EXPECT_EQ(got.can_id, 0x120u);
}

TEST(SocketCan, CanplayerReplaysTheCandumpLog) {
  char dir[] = "/tmp/gonio-canplayer.XXXXXX";
  ASSERT_TRUE(mkdtemp(dir));
  CandumpLogConfig lc;
  lc.path = std::string(dir) + "/replay.log";
  std::string err;
  std::vector<CanFrame> frames;
  {
    std::int64_t t = 1'765'600'000'000'000'000;
    auto log = CandumpLogWriter::open(lc, &err, [&] { return t += 1'000'000; });
    ASSERT_TRUE(log) << err;
    CanEncoderConfig ec;
    ec.axis_count = 2;
    const CanEncoder enc(ec);
    for (int i = 0; i < 6; ++i) {
      Measurement m = sample(i);
      m.axis = i % 2;
      for (const CanFrame& f : enc.encode(m)) {
        ASSERT_EQ(log->write(f), WriteResult::kOk);
        frames.push_back(f);
      }
    }
    CanEncoderConfig ext;
    ext.extended_ids = true;
    for (const CanFrame& f : CanEncoder(ext).encode(sample(7))) {
      ASSERT_EQ(log->write(f), WriteResult::kOk);
      frames.push_back(f);
    }
  }
  RawSocket reader;
  ASSERT_EQ(sh("canplayer -t -I " + lc.path + " vcan0=can0"), 0);
  for (const CanFrame& f : frames) {
    can_frame got{};
    ASSERT_TRUE(reader.recv(&got, 5000)) << "canplayer sent fewer frames than the log holds";
    EXPECT_EQ(got.can_id, f.extended ? (f.id | CAN_EFF_FLAG) : f.id);
    EXPECT_EQ(got.len, f.dlc);
    EXPECT_EQ(0, std::memcmp(got.data, f.data.data(), f.dlc));
  }
  can_frame extra{};
  EXPECT_FALSE(reader.recv(&extra, 200));
  std::printf("canplayer replayed %zu frames from the writer's log onto vcan0, all equal\n",
              frames.size());
}

}  // namespace
}  // namespace gonio::bus::can

int main(int argc, char** argv) {
  const int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) {
    std::printf(
        "SKIP: this kernel has no SocketCAN (%s); ctest runs this test in a VM "
        "(can_socketcan_vm)\n",
        std::strerror(errno));
    return 77;
  }
  close(s);
  if (if_nametoindex(gonio::bus::can::kIf) == 0) {
    std::printf("SKIP: no %s interface (ip link add dev vcan0 type vcan && ip link set vcan0 up)\n",
                gonio::bus::can::kIf);
    return 77;
  }
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
