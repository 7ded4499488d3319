// CanEncoder: the frames one Measurement becomes, decoded back by hand from
// the layout documented in encoder.h (the DBC test checks the same layout
// through cantools).
#include "gonio/bus/can/encoder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace gonio::bus::can {
namespace {

std::uint64_t le(const CanFrame& f, int byte, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= std::uint64_t{f.data[byte + i]} << (8 * i);
  return v;
}
std::int64_t sle(const CanFrame& f, int byte, int bytes) {
  const std::uint64_t v = le(f, byte, bytes);
  const std::uint64_t sign = std::uint64_t{1} << (8 * bytes - 1);
  return static_cast<std::int64_t>((v ^ sign) - sign);
}

Measurement goodMeasurement() {
  Measurement m;
  m.axis = 0;
  m.counter = 1234;
  m.t_capture_mono_ns = 5'000'000'000;
  m.t_result_mono_ns = 5'002'345'678;
  m.t_capture_wall_ns = 1'700'000'000'123'456'789;
  m.valid = true;
  m.rate_valid = true;
  m.angle_deg = -12.34567;
  m.rate_deg_s = 3.1415;
  m.rate_sigma_deg_s = 0.2714;
  m.sigma_deg = 0.0021;
  m.points = 48;
  m.status = kStatusOk;
  return m;
}

TEST(CanEncoder, RoundTripsEverySignal) {
  const CanEncoder enc(CanEncoderConfig{});
  const CanFrames frames = enc.encode(goodMeasurement());
  ASSERT_EQ(frames.size(), 4u);
  const CanFrame& a = frames[0];
  EXPECT_EQ(a.id, 0x120u);
  EXPECT_FALSE(a.extended);
  EXPECT_EQ(a.dlc, 8);
  EXPECT_NEAR(sle(a, 0, 4) * kAngleLsbDeg, -12.34567, 0.5 * kAngleLsbDeg);
  EXPECT_EQ(le(a, 4, 2), kStatusOk);
  EXPECT_EQ(a.data[6], 1234 % 256);
  EXPECT_EQ(a.data[7], 48);

  const CanFrame& r = frames[1];
  EXPECT_EQ(r.id, 0x121u);
  EXPECT_NEAR(sle(r, 0, 3) * kRateLsbDegS, 3.1415, 0.5 * kRateLsbDegS);
  EXPECT_EQ(le(r, 3, 2), 21u);   // 0.0021 deg / 0.0001
  EXPECT_EQ(le(r, 5, 2), 235u);  // 2.345678 ms / 0.01 ms, rounded
  EXPECT_EQ(r.data[7], 1234 % 256);

  const CanFrame& t = frames[2];
  EXPECT_EQ(t.id, 0x122u);
  EXPECT_EQ(le(t, 0, 7), 1'700'000'000'123'456u);
  EXPECT_EQ(t.data[7], 1234 % 256);

  const CanFrame& s = frames[3];
  EXPECT_EQ(s.id, 0x123u);
  EXPECT_EQ(le(s, 0, 2), 271u);  // 0.2714 deg/s / 0.001, rounded
  EXPECT_EQ(le(s, 2, 5), 0u);
  EXPECT_EQ(s.data[7], 1234 % 256);
}

TEST(CanEncoder, OptionalFramesCanBeLeftOut) {
  CanEncoderConfig c;
  c.send_rate_frame = false;
  c.send_time_frame = false;
  const CanFrames frames = CanEncoder(c).encode(goodMeasurement());
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].id, 0x120u);
}

TEST(CanEncoder, AngleWrapsIntoHalfOpenRange) {
  EXPECT_EQ(angleToRaw(180.0), 1800000);
  EXPECT_EQ(angleToRaw(-180.0), 1800000);      // (-180, 180]: -180 reads +180
  EXPECT_EQ(angleToRaw(-179.99999), 1800000);  // rounds to -180.0000, which reads +180
  EXPECT_EQ(angleToRaw(179.9999), 1799999);
  EXPECT_EQ(angleToRaw(-179.9999), -1799999);
  EXPECT_EQ(angleToRaw(190.0), -1700000);
  EXPECT_EQ(angleToRaw(-190.0), 1700000);
  EXPECT_EQ(angleToRaw(720.0001), 1);
  EXPECT_EQ(angleToRaw(0.00005), 1);  // round half away from zero
  EXPECT_EQ(angleToRaw(-0.00004), 0);
}

TEST(CanEncoder, NonFiniteValuesUseTheInvalidCodes) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(angleToRaw(nan), kAngleInvalidRaw);
  EXPECT_EQ(angleToRaw(inf), kAngleInvalidRaw);
  EXPECT_EQ(rateToRaw(nan), kRateInvalidRaw);
  EXPECT_EQ(sigmaToRaw(nan), kSigmaUnknownRaw);
  EXPECT_EQ(sigmaToRaw(-1.0), kSigmaUnknownRaw);
}

TEST(CanEncoder, RateAndSigmaSaturate) {
  EXPECT_EQ(rateToRaw(1e9), kRateMaxRaw);
  EXPECT_EQ(rateToRaw(-1e9), -kRateMaxRaw);  // never the invalid code
  EXPECT_EQ(rateToRaw(std::numeric_limits<double>::infinity()), kRateInvalidRaw);
  EXPECT_EQ(rateToRaw(8388.607), kRateMaxRaw);
  EXPECT_EQ(rateToRaw(-100.0), -100000);
  EXPECT_EQ(sigmaToRaw(100.0), kSigmaUnknownRaw);
  EXPECT_EQ(sigmaToRaw(6.5534), 65534);

  Measurement m = goodMeasurement();
  m.rate_deg_s = -1e6;
  const CanFrames f = CanEncoder(CanEncoderConfig{}).encode(m);
  EXPECT_EQ(sle(f[1], 0, 3), -kRateMaxRaw);
}

TEST(CanEncoder, NanAngleIsNeverOk) {
  Measurement m = goodMeasurement();
  m.angle_deg = std::numeric_limits<double>::quiet_NaN();
  const CanFrames f = CanEncoder(CanEncoderConfig{}).encode(m);
  EXPECT_EQ(le(f[0], 4, 2) & kStatusOk, 0u);
  EXPECT_EQ(sle(f[0], 0, 4), kAngleInvalidRaw);
}

TEST(CanEncoder, OkNeedsValidAndNoFaultBit) {
  const CanEncoder enc(CanEncoderConfig{});
  Measurement m = goodMeasurement();
  m.valid = false;
  EXPECT_EQ(le(enc.encode(m)[0], 4, 2) & kStatusOk, 0u);
  for (std::uint16_t fault :
       {kStatusNoTarget, kStatusIneligible, kStatusCalibrationMissing, kStatusCameraFault,
        kStatusStale, kStatusUncertain, kStatusDisabled, kStatusCalibrationMismatch}) {
    m = goodMeasurement();
    m.status = kStatusOk | fault;
    const std::uint64_t st = le(enc.encode(m)[0], 4, 2);
    EXPECT_EQ(st & kStatusOk, 0u) << "fault bit " << fault;
    EXPECT_EQ(st & fault, fault) << "fault bit " << fault << " must be published";
  }
  m = goodMeasurement();
  m.status = kStatusStale;  // a stale angle still goes out, flagged, never as ok
  m.angle_deg = 10;
  const CanFrames f = enc.encode(m);
  EXPECT_EQ(sle(f[0], 0, 4), 100000);
  EXPECT_EQ(le(f[0], 4, 2), kStatusStale);
}

// The filter's rate before it has converged (start, reload, jump) goes out as
// "Invalid", even next to an ok angle; so does the rate of any angle not ok.
TEST(CanEncoder, RateIsInvalidUnlessKnownAndTheAngleOk) {
  const CanEncoder enc(CanEncoderConfig{});
  Measurement m = goodMeasurement();
  m.rate_valid = false;
  m.rate_deg_s = 0.0;  // the placeholder of a filter without a rate
  CanFrames f = enc.encode(m);
  EXPECT_EQ(le(f[0], 4, 2), kStatusOk) << "the angle itself is fine";
  EXPECT_EQ(sle(f[1], 0, 3), kRateInvalidRaw);
  EXPECT_EQ(le(f[1], 3, 2), 21u) << "sigma and latency still go out";
  EXPECT_EQ(le(f[3], 0, 2), kSigmaUnknownRaw) << "no rate, no rate sigma";

  for (auto spoil : {+[](Measurement& x) { x.valid = false; },
                     +[](Measurement& x) { x.status = kStatusOk | kStatusStale; },
                     +[](Measurement& x) { x.status = kStatusOk | kStatusCalibrationMismatch; },
                     +[](Measurement& x) { x.angle_deg = std::nan(""); }}) {
    m = goodMeasurement();
    spoil(m);
    f = enc.encode(m);
    EXPECT_EQ(le(f[0], 4, 2) & kStatusOk, 0u);
    EXPECT_EQ(sle(f[1], 0, 3), kRateInvalidRaw);
    EXPECT_EQ(le(f[3], 0, 2), kSigmaUnknownRaw);
  }
  m = goodMeasurement();
  EXPECT_EQ(sle(enc.encode(m)[1], 0, 3), 3142) << "3.1415 deg/s, known: published";
}

// Status bit 8 (the moved-camera alarm) is bit 40: bit 0 of byte 5 (StatusExt).
TEST(CanEncoder, CalibrationMismatchIsBit40) {
  Measurement m = goodMeasurement();
  m.status = kStatusOk | kStatusCalibrationMismatch;
  const CanFrames f = CanEncoder(CanEncoderConfig{}).encode(m);
  EXPECT_EQ(f[0].data[4], 0x00) << "Ok cleared, no other bit";
  EXPECT_EQ(f[0].data[5], 0x01);
}

TEST(CanEncoder, CounterWrapsModulo256AndPointsSaturate) {
  const CanEncoder enc(CanEncoderConfig{});
  Measurement m = goodMeasurement();
  for (std::uint32_t c : {255u, 256u, 257u, 0xFFFFFFFFu, 0u}) {
    m.counter = c;
    const CanFrames f = enc.encode(m);
    for (const CanFrame& fr : f) {
      const int byte = fr.id == 0x120 ? 6 : 7;
      EXPECT_EQ(fr.data[byte], c & 0xFF) << "counter " << c << " frame 0x" << std::hex << fr.id;
    }
  }
  m.points = 1000;
  EXPECT_EQ(enc.encode(m)[0].data[7], 255);
}

TEST(CanEncoder, TimestampsClampAndLatencySaturates) {
  const CanEncoder enc(CanEncoderConfig{});
  Measurement m = goodMeasurement();
  m.t_capture_wall_ns = 0;
  m.t_result_mono_ns = m.t_capture_mono_ns + 2'000'000'000;  // 2 s
  CanFrames f = enc.encode(m);
  EXPECT_EQ(le(f[2], 0, 7), 0u);
  EXPECT_EQ(le(f[1], 5, 2), 0xFFFFu);
  m.t_result_mono_ns = m.t_capture_mono_ns - 5;  // clock mix-up: never negative
  f = enc.encode(m);
  EXPECT_EQ(le(f[1], 5, 2), 0u);
}

TEST(CanEncoder, IdsFollowBaseStrideAndWidth) {
  CanEncoderConfig c;
  c.base_id = 0x300;
  c.axis_stride = 0x20;
  c.axis_count = 3;
  Measurement m = goodMeasurement();
  m.axis = 2;
  CanFrames f = CanEncoder(c).encode(m);
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f[0].id, 0x340u);
  EXPECT_EQ(f[1].id, 0x341u);
  EXPECT_EQ(f[2].id, 0x342u);
  EXPECT_EQ(f[3].id, 0x343u);

  c.extended_ids = true;
  c.base_id = 0x18FF1000;
  f = CanEncoder(c).encode(m);
  EXPECT_TRUE(f[0].extended);
  EXPECT_EQ(f[0].id, 0x18FF1040u);
  EXPECT_EQ(CanEncoder(c).commandIds(),
            (std::vector<std::uint32_t>{0x18FF1008, 0x18FF1028, 0x18FF1048}));
}

TEST(CanEncoder, AxisOutsideTheConfigGivesNoFrames) {
  Measurement m = goodMeasurement();
  m.axis = 1;
  EXPECT_TRUE(CanEncoder(CanEncoderConfig{}).encode(m).empty());
  m.axis = -1;
  EXPECT_TRUE(CanEncoder(CanEncoderConfig{}).encode(m).empty());
}

TEST(CanEncoder, EncodingIsDeterministic) {
  const CanEncoder enc(CanEncoderConfig{});
  const CanFrames a = enc.encode(goodMeasurement());
  const CanFrames b = enc.encode(goodMeasurement());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]);
  // Bytes of the reference measurement, pinned: a layout change must be deliberate.
  const std::array<std::uint8_t, 8> angle{0xBF, 0x1D, 0xFE, 0xFF, 0x01, 0x00, 0xD2, 0x30};
  EXPECT_EQ(a[0].data, angle);
}

TEST(CanCommand, DecodesGoodFrames) {
  CanEncoderConfig c;
  c.axis_count = 2;
  const CanEncoder enc(c);
  CanFrame f;
  f.id = 0x128;
  f.dlc = 2;
  f.data[0] = 0x01;
  f.data[1] = 0xFE;
  auto cmd = enc.decodeCommand(f);
  ASSERT_TRUE(cmd);
  EXPECT_EQ(cmd->axis, 0);
  EXPECT_EQ(cmd->code, CanCommand::Code::kTare);
  EXPECT_EQ(cmd->reference_deg, 0.0);

  f.id = 0x138;
  f.data[0] = 0x04;
  f.data[1] = 0xFB;
  cmd = enc.decodeCommand(f);
  ASSERT_TRUE(cmd);
  EXPECT_EQ(cmd->axis, 1);
  EXPECT_EQ(cmd->code, CanCommand::Code::kDisable);

  for (auto code : {CanCommand::Code::kTare, CanCommand::Code::kClearTare,
                    CanCommand::Code::kEnable, CanCommand::Code::kDisable}) {
    CanCommand in{1, code, code == CanCommand::Code::kTare ? -45.5 : 0.0};
    auto out = enc.decodeCommand(enc.encodeCommand(in));
    ASSERT_TRUE(out);
    EXPECT_EQ(out->axis, 1);
    EXPECT_EQ(out->code, code);
    EXPECT_NEAR(out->reference_deg, in.reference_deg, 1e-9);
  }
}

TEST(CanCommand, RejectsGarbage) {
  CanEncoderConfig c;
  c.axis_count = 2;
  const CanEncoder enc(c);
  const CanFrame good = enc.encodeCommand({0, CanCommand::Code::kEnable, 0});
  ASSERT_TRUE(enc.decodeCommand(good));
  auto bad = [&](auto mutate) {
    CanFrame f = good;
    mutate(f);
    return !enc.decodeCommand(f).has_value();
  };
  EXPECT_TRUE(bad([](CanFrame& f) { f.id = 0x120; }));       // a data frame id
  EXPECT_TRUE(bad([](CanFrame& f) { f.id = 0x148; }));       // axis 2 does not exist
  EXPECT_TRUE(bad([](CanFrame& f) { f.id = 0x028; }));       // below base
  EXPECT_TRUE(bad([](CanFrame& f) { f.extended = true; }));  // wrong id width
  EXPECT_TRUE(bad([](CanFrame& f) { f.data[1] = 0x00; }));   // check byte
  EXPECT_TRUE(bad([](CanFrame& f) {
    f.data[0] = 9;
    f.data[1] = 0xF6;
  }));  // unknown code
  EXPECT_TRUE(bad([](CanFrame& f) {
    f.data[0] = 0;
    f.data[1] = 0xFF;
  }));  // code 0
  EXPECT_TRUE(bad([](CanFrame& f) { f.dlc = 1; }));
  EXPECT_TRUE(bad([](CanFrame& f) { f.dlc = 0; }));
  EXPECT_TRUE(bad([](CanFrame& f) { f.dlc = 4; }));
  EXPECT_TRUE(bad([](CanFrame& f) { f.data[7] = 1; }));  // reserved byte
  EXPECT_TRUE(bad([](CanFrame& f) { f.data[2] = 1; }));  // reference on a non-tare
  CanFrame tare = enc.encodeCommand({0, CanCommand::Code::kTare, 0});
  tare.data[5] = 0x7F;  // reference far beyond 180 deg
  EXPECT_FALSE(enc.decodeCommand(tare));
  // All-0xFF and all-zero frames on the command id.
  CanFrame f = good;
  f.data.fill(0xFF);
  EXPECT_FALSE(enc.decodeCommand(f));
  f.data.fill(0);
  EXPECT_FALSE(enc.decodeCommand(f));

  CanEncoderConfig off = c;
  off.commands_enabled = false;
  EXPECT_FALSE(CanEncoder(off).decodeCommand(good));
  EXPECT_TRUE(CanEncoder(off).commandIds().empty());
}

TEST(CanEncoderConfig, DefaultsAreValid) { EXPECT_EQ(CanEncoderConfig{}.validate(), ""); }

TEST(CanEncoderConfig, ExplainsWhatIsWrong) {
  CanEncoderConfig c;
  c.base_id = 0x800;
  EXPECT_NE(c.validate().find("base_id 0x800 does not fit an 11-bit standard id"),
            std::string::npos)
      << c.validate();
  c.extended_ids = true;
  EXPECT_EQ(c.validate(), "");

  c = {};
  c.base_id = 0x7F0;
  c.axis_count = 2;
  EXPECT_NE(c.validate().find("past the largest 11-bit standard id 0x7FF"), std::string::npos)
      << c.validate();
  c = {};
  c.axis_stride = 4;
  EXPECT_NE(c.validate().find("axis_stride is 4, must be at least 9"), std::string::npos);
  c = {};
  c.axis_count = 0;
  EXPECT_NE(c.validate().find("axis_count is 0"), std::string::npos);
  c = {};
  c.publish_period_ms = -5;
  EXPECT_NE(c.validate().find("publish_period_ms is -5"), std::string::npos);
  c = {};
  c.axis_count = 0;
  c.axis_stride = 1;
  EXPECT_NE(c.validate().find("; "), std::string::npos) << "both problems named: " << c.validate();
}

TEST(CanDbc, ShippedFileMatchesTheEncoder) {
  CanEncoderConfig c;
  c.axis_count = 4;
  std::ifstream in(GONIO_SOURCE_DIR "/config/gonio.dbc");
  ASSERT_TRUE(in) << "config/gonio.dbc missing";
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), makeDbc(c)) << "config/gonio.dbc is out of date: regenerate it with\n  "
                                  << GONIO_BINARY_DIR
      "/bin/gonio-can-dbc --axes 4 > config/gonio.dbc";
}

}  // namespace
}  // namespace gonio::bus::can
