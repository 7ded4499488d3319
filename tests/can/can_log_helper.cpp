// Test helper for candump_dbc_test.py: encodes a fixed set of measurements
// (ordinary values and every edge the encoder handles) with the real encoder,
// writes them with the real CandumpLogWriter, and prints each measurement as
// one JSON line on stdout so the Python side can check what cantools decodes.
//   can_log_helper LOG [--extended]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "gonio/bus/can/candump_log.h"
#include "gonio/bus/can/encoder.h"

using namespace gonio::bus;
using namespace gonio::bus::can;

namespace {

std::string num(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "\"nan\"" : (v > 0 ? "\"inf\"" : "\"-inf\"");
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// Ordinary values and every edge the encoder handles.
std::vector<Measurement> testMeasurements() {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Measurement> ms;
  const std::int64_t t0_wall = 1'765'600'000'000'000'000;  // 2025-12-13
  for (int i = 0; i < 40; ++i) {
    Measurement m;
    m.axis = i % 4;
    m.counter = static_cast<std::uint32_t>(250 + i);  // wraps past 255
    m.sequence = 1000 + i;
    m.t_capture_mono_ns = 1'000'000'000 + i * 10'000'000LL;
    m.t_result_mono_ns = m.t_capture_mono_ns + 1'234'567 + i * 1000;
    m.t_capture_wall_ns = t0_wall + i * 10'000'123LL;
    m.valid = true;
    m.rate_valid = true;
    m.status = kStatusOk;
    m.angle_deg = -179.5 + i * 9.2345678;
    m.rate_deg_s = -50.0 + i * 2.5001;
    m.rate_sigma_deg_s = 0.0123 * i;
    m.sigma_deg = 0.0005 * i;
    m.points = static_cast<std::uint16_t>(48 - i % 7);
    ms.push_back(m);
  }
  // Edges: NaN angle, stale, saturated rate, huge sigma, -180, 180, many points,
  // a rate the filter does not know yet next to an ok angle, the moved-camera alarm.
  ms[3].angle_deg = nan;
  ms[5].status = kStatusOk | kStatusStale;
  ms[6].status = kStatusNoTarget | kStatusCameraFault;
  ms[6].valid = false;
  ms[7].rate_deg_s = 1e5;
  ms[8].rate_deg_s = -1e5;
  ms[9].rate_deg_s = nan;
  ms[10].sigma_deg = 42;
  ms[11].angle_deg = -180;
  ms[12].angle_deg = 180;
  ms[13].points = 600;
  ms[14].status = kStatusOk | kStatusIneligible | kStatusCalibrationMissing | kStatusUncertain |
                  kStatusDisabled;
  ms[15].angle_deg = 359.99995;
  ms[16].rate_valid = false;
  ms[16].rate_deg_s = 0.0;
  ms[17].status = kStatusOk | kStatusCalibrationMismatch;
  ms[18].status = kStatusCalibrationMismatch | kStatusUncertain;
  ms[18].valid = false;
  ms[19].rate_sigma_deg_s = 1e3;  // saturates: "65.535 or more"
  ms[20].rate_sigma_deg_s = nan;
  return ms;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: can_log_helper LOG [--extended]\n");
    return 2;
  }
  CanEncoderConfig ec;
  ec.axis_count = 4;
  if (argc > 2 && std::strcmp(argv[2], "--extended") == 0) {
    ec.extended_ids = true;
    ec.base_id = 0x18FF1000;
  }
  const CanEncoder enc(ec);
  CandumpLogConfig lc;
  lc.path = argv[1];
  lc.append = false;
  std::int64_t t_line_ns = 0;
  std::string err;
  auto log = CandumpLogWriter::open(lc, &err, [&] { return t_line_ns; });
  if (!log) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  const std::vector<Measurement> ms = testMeasurements();
  for (const Measurement& m : ms) {
    t_line_ns = m.t_result_mono_ns + 1'765'600'000'000'000'000;
    for (const CanFrame& f : enc.encode(m)) {
      if (log->write(f) != WriteResult::kOk) {
        std::fprintf(stderr, "%s\n", log->error().c_str());
        return 1;
      }
    }
    std::printf(
        "{\"axis\": %d, \"counter\": %u, \"t_capture_mono_ns\": %lld, \"t_result_mono_ns\": %lld, "
        "\"t_capture_wall_ns\": %lld, \"valid\": %s, \"angle_deg\": %s, \"rate_deg_s\": %s, "
        "\"sigma_deg\": %s, \"points\": %u, \"status\": %u, \"rate_valid\": %s, "
        "\"rate_sigma_deg_s\": %s}\n",
        m.axis, m.counter, static_cast<long long>(m.t_capture_mono_ns),
        static_cast<long long>(m.t_result_mono_ns), static_cast<long long>(m.t_capture_wall_ns),
        m.valid ? "true" : "false", num(m.angle_deg).c_str(), num(m.rate_deg_s).c_str(),
        num(m.sigma_deg).c_str(), m.points, m.status, m.rate_valid ? "true" : "false",
        num(m.rate_sigma_deg_s).c_str());
  }
  // The command frames a bench would send (CMD is in the DBC too).
  const CanCommand commands[] = {
      {0, CanCommand::Code::kTare, 0.0},      {1, CanCommand::Code::kTare, -12.3456},
      {2, CanCommand::Code::kClearTare, 0.0}, {3, CanCommand::Code::kEnable, 0.0},
      {3, CanCommand::Code::kDisable, 0.0},   {0, CanCommand::Code::kTare, 180.0}};
  for (const CanCommand& c : commands) {
    const CanFrame f = enc.encodeCommand(c);
    if (!enc.decodeCommand(f)) return 1;
    if (log->write(f) != WriteResult::kOk) return 1;
    std::printf("{\"command\": {\"axis\": %d, \"code\": %d, \"reference_deg\": %s}}\n", c.axis,
                static_cast<int>(c.code), num(c.reference_deg).c_str());
  }
  return 0;
}
