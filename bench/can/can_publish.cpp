// Cost of publishing one measurement on CAN (Google Benchmark), the CAN share
// of the frame-arrival -> bus latency budget (issue 3: p99 <= 5 ms):
//   encode()                      4 frames (ANGLE, RATE, TIME, RATESIGMA) from a Measurement
//   encode + CandumpLogWriter     4 lines appended to a log file (one write(2)
//                                 each, fdatasync once a second as configured)
//   encode + SocketCanTransport   4 frames to vcan0 (only where vcan0 exists)
// Each iteration is timed on its own; p50/p99/max are per publish (4 frames).
//   build/bin/can_publish [--benchmark_filter=...]  [GONIO_CAN_BENCH_DIR=dir for the log]
#include <benchmark/benchmark.h>
#include <net/if.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

#include "gonio/bus/can/candump_log.h"
#include "gonio/bus/can/encoder.h"
#include "gonio/bus/can/socketcan.h"

using namespace gonio::bus;
using namespace gonio::bus::can;

namespace {

Measurement sample(std::uint32_t i) {
  Measurement m;
  m.counter = i;
  m.valid = true;
  m.status = kStatusOk;
  m.angle_deg = -12.3456 + 1e-3 * (i % 1000);
  m.rate_deg_s = 3.2;
  m.sigma_deg = 0.002;
  m.points = 48;
  m.t_capture_wall_ns = 1'765'600'000'000'000'000 + std::int64_t{i} * 10'000'000;
  m.t_capture_mono_ns = std::int64_t{i} * 10'000'000;
  m.t_result_mono_ns = m.t_capture_mono_ns + 1'000'000;
  return m;
}

// Runs `publish` once per iteration, timing each call; reports percentiles.
template <typename F>
void timed(benchmark::State& state, F publish) {
  std::vector<double> us;
  us.reserve(1 << 20);
  std::uint32_t i = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    publish(sample(i++));
    const auto t1 = std::chrono::steady_clock::now();
    if (us.size() < us.capacity())
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  std::sort(us.begin(), us.end());
  if (us.empty()) return;
  state.counters["p50_us"] = us[us.size() / 2];
  state.counters["p99_us"] = us[us.size() * 99 / 100];
  state.counters["max_us"] = us.back();
}

void BM_Encode(benchmark::State& state) {
  const CanEncoder enc(CanEncoderConfig{});
  timed(state, [&](const Measurement& m) { benchmark::DoNotOptimize(enc.encode(m)); });
}
BENCHMARK(BM_Encode);

void BM_EncodeAndLog(benchmark::State& state) {
  const CanEncoder enc(CanEncoderConfig{});
  const char* dir = std::getenv("GONIO_CAN_BENCH_DIR");
  CandumpLogConfig c;
  c.path = std::string(dir ? dir : "/tmp") + "/gonio-can-bench.log";
  c.append = false;
  std::string err;
  auto log = CandumpLogWriter::open(c, &err);
  if (!log) {
    state.SkipWithError(err.c_str());
    return;
  }
  timed(state, [&](const Measurement& m) {
    for (const CanFrame& f : enc.encode(m)) log->write(f);
  });
  state.counters["errors"] = static_cast<double>(log->counters().write_errors);
  log.reset();
  unlink(c.path.c_str());
  unlink((c.path + ".1").c_str());
}
BENCHMARK(BM_EncodeAndLog);

void BM_EncodeAndSocketCan(benchmark::State& state) {
  if (if_nametoindex("vcan0") == 0) {
    state.SkipWithError("no vcan0 here (the host kernel has no CAN)");
    return;
  }
  const CanEncoder enc(CanEncoderConfig{});
  SocketCanConfig c;
  c.interface = "vcan0";
  std::string err;
  auto t = SocketCanTransport::open(c, &err);
  if (!t) {
    state.SkipWithError(err.c_str());
    return;
  }
  timed(state, [&](const Measurement& m) {
    for (const CanFrame& f : enc.encode(m)) t->write(f);
  });
  state.counters["dropped"] = static_cast<double>(t->counters().frames_dropped);
}
BENCHMARK(BM_EncodeAndSocketCan);

}  // namespace

BENCHMARK_MAIN();
