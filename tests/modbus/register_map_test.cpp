#include "gonio/bus/modbus/register_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "gonio/bus/modbus/modbus_server.h"
#include "gonio/bus/modbus/request.h"

namespace gm = gonio::bus::modbus;
using gm::WordOrder;
namespace reg = gm::reg;

TEST(ModbusWords, FloatAbcdPutsTheHighWordFirst) {
  std::uint16_t r[2];
  gm::putF32(r, 1.0f, WordOrder::kHighFirst);  // 0x3F800000
  EXPECT_EQ(r[0], 0x3F80);
  EXPECT_EQ(r[1], 0x0000);
  gm::putF32(r, -2.5f, WordOrder::kHighFirst);  // 0xC0200000
  EXPECT_EQ(r[0], 0xC020);
  EXPECT_EQ(gm::getF32(r, WordOrder::kHighFirst), -2.5f);
}

TEST(ModbusWords, FloatCdabPutsTheLowWordFirst) {
  std::uint16_t r[2];
  gm::putF32(r, 123.456f, WordOrder::kLowFirst);
  std::uint32_t bits;
  const float f = 123.456f;
  std::memcpy(&bits, &f, 4);
  EXPECT_EQ(r[0], bits & 0xFFFF);
  EXPECT_EQ(r[1], bits >> 16);
  EXPECT_EQ(gm::getF32(r, WordOrder::kLowFirst), 123.456f);
}

TEST(ModbusWords, U64WordOrderCoversAllFourWords) {
  std::uint16_t r[4];
  gm::putU64(r, 0x0123456789ABCDEFull, WordOrder::kHighFirst);
  EXPECT_EQ(r[0], 0x0123);
  EXPECT_EQ(r[3], 0xCDEF);
  gm::putU64(r, 0x0123456789ABCDEFull, WordOrder::kLowFirst);
  EXPECT_EQ(r[0], 0xCDEF);
  EXPECT_EQ(r[3], 0x0123);
  EXPECT_EQ(gm::getU64(r, WordOrder::kLowFirst), 0x0123456789ABCDEFull);
}

namespace {
gm::AxisSnapshot freshSnapshot(std::int64_t t_capture_ns) {
  gm::AxisSnapshot a;
  a.has_measurement = true;
  a.m.angle_deg = -12.3456;
  a.m.rate_deg_s = 1.5;
  a.m.rate_sigma_deg_s = 0.25;
  a.m.sigma_deg = 0.002;
  a.m.points = 48;
  a.m.status = gonio::bus::kStatusOk;
  a.m.valid = true;
  a.m.rate_valid = true;
  a.m.counter = 0xDEADBEEF;
  a.m.sequence = 0x100000002ull;
  a.m.t_capture_mono_ns = t_capture_ns;
  a.m.t_capture_wall_ns = 1700000000123456789;
  return a;
}
}  // namespace

TEST(ModbusBlock, FreshMeasurementEncodesEveryField) {
  const auto a = freshSnapshot(1000000000);
  std::uint16_t b[reg::kStride];
  gm::encodeAxisBlock(a, 3, 1000000000 + 7500000, 200, WordOrder::kHighFirst, b);
  EXPECT_FLOAT_EQ(gm::getF32(b + reg::kAngleF32, WordOrder::kHighFirst), -12.3456f);
  EXPECT_EQ(static_cast<std::int32_t>(gm::getU32(b + reg::kAngleMilliI32, WordOrder::kHighFirst)),
            -12346);
  EXPECT_FLOAT_EQ(gm::getF32(b + reg::kRateF32, WordOrder::kHighFirst), 1.5f);
  EXPECT_FLOAT_EQ(gm::getF32(b + reg::kSigmaF32, WordOrder::kHighFirst), 0.002f);
  EXPECT_EQ(b[reg::kStatus], gonio::bus::kStatusOk);
  EXPECT_EQ(b[reg::kPoints], 48);
  EXPECT_EQ(gm::getU32(b + reg::kCounterU32, WordOrder::kHighFirst), 0xDEADBEEF);
  EXPECT_EQ(gm::getU64(b + reg::kSequenceU64, WordOrder::kHighFirst), 0x100000002ull);
  EXPECT_EQ(gm::getU32(b + reg::kAgeMsU32, WordOrder::kHighFirst), 7u);
  EXPECT_EQ(b[reg::kStale], 0);
  EXPECT_EQ(b[reg::kValid], 1);
  EXPECT_EQ(b[reg::kRateValid], 1);
  EXPECT_FLOAT_EQ(gm::getF32(b + reg::kRateSigmaF32, WordOrder::kHighFirst), 0.25f);
  EXPECT_EQ(gm::getU64(b + reg::kCaptureWallUsU64, WordOrder::kHighFirst), 1700000000123456ull);
  EXPECT_EQ(b[reg::kAxis], 3);
  EXPECT_EQ(b[reg::kStaleTimeoutMs], 200);
  EXPECT_EQ(b[reg::kDirection], 1);
  EXPECT_EQ(b[reg::kEnable], 1);
  for (int i = reg::kRateSigmaF32 + 2; i < reg::kTareCommand; ++i) EXPECT_EQ(b[i], 0) << i;
  for (int i = reg::kUsed; i < reg::kStride; ++i) EXPECT_EQ(b[i], 0) << i;
}

// The rate of a filter that has not converged (start, reload, jump) goes out
// as NaN with rate_valid 0, even next to an ok angle; so does every rate of
// an angle that is not ok (stale, a fault, not valid).
TEST(ModbusBlock, UnknownRateIsNanWithItsFlagCleared) {
  auto a = freshSnapshot(1000);
  a.m.rate_valid = false;
  a.m.rate_deg_s = 0.0;  // the filter's placeholder: must not read as a standstill
  std::uint16_t b[reg::kStride];
  gm::encodeAxisBlock(a, 0, 1000, 200, WordOrder::kHighFirst, b);
  EXPECT_EQ(b[reg::kValid], 1) << "the angle itself is fine";
  EXPECT_EQ(b[reg::kRateValid], 0);
  EXPECT_TRUE(std::isnan(gm::getF32(b + reg::kRateF32, WordOrder::kHighFirst)));
  EXPECT_EQ(b[reg::kRateF32], 0x7FC0) << "the quiet NaN 0x7FC00000, high word first";
  EXPECT_TRUE(std::isnan(gm::getF32(b + reg::kRateSigmaF32, WordOrder::kHighFirst)))
      << "no sigma for a rate that is not known";

  a = freshSnapshot(1000);
  gm::encodeAxisBlock(a, 0, 1000 + 201000000, 200, WordOrder::kLowFirst, b);  // stale at read time
  EXPECT_EQ(b[reg::kRateValid], 0);
  EXPECT_TRUE(std::isnan(gm::getF32(b + reg::kRateF32, WordOrder::kLowFirst)));
  a.m.valid = false;
  gm::encodeAxisBlock(a, 0, 1000, 200, WordOrder::kHighFirst, b);
  EXPECT_EQ(b[reg::kRateValid], 0);
  a = freshSnapshot(1000);
  a.m.rate_deg_s = std::nan("");
  gm::encodeAxisBlock(a, 0, 1000, 200, WordOrder::kHighFirst, b);
  EXPECT_EQ(b[reg::kRateValid], 0);
}

// Ok never goes out with a fault bit, the moved-camera alarm included, and
// the bit itself reaches the status register.
TEST(ModbusBlock, FaultBitsClearOkCalibrationMismatchIncluded) {
  using namespace gonio::bus;
  for (std::uint16_t fault :
       {kStatusNoTarget, kStatusIneligible, kStatusCalibrationMissing, kStatusCameraFault,
        kStatusUncertain, kStatusDisabled, kStatusCalibrationMismatch}) {
    auto a = freshSnapshot(1000);
    a.m.status = kStatusOk | fault;
    std::uint16_t b[reg::kStride];
    gm::encodeAxisBlock(a, 0, 1000, 200, WordOrder::kHighFirst, b);
    EXPECT_EQ(b[reg::kStatus], fault) << "fault " << fault;
    EXPECT_EQ(b[reg::kValid], 0) << "fault " << fault;
    EXPECT_EQ(b[reg::kRateValid], 0) << "fault " << fault;
  }
  EXPECT_EQ(kStatusCalibrationMismatch, 0x100);
  EXPECT_NE(kStatusFaultBits & kStatusCalibrationMismatch, 0);
}

TEST(ModbusBlock, OldMeasurementIsStaleAndNotOk) {
  const auto a = freshSnapshot(1000000000);
  std::uint16_t b[reg::kStride];
  gm::encodeAxisBlock(a, 0, 1000000000 + 201000000, 200, WordOrder::kHighFirst, b);
  EXPECT_EQ(b[reg::kStatus], gonio::bus::kStatusStale);
  EXPECT_EQ(b[reg::kStale], 1);
  EXPECT_EQ(b[reg::kValid], 0);
  EXPECT_EQ(gm::getU32(b + reg::kAgeMsU32, WordOrder::kHighFirst), 201u);
}

TEST(ModbusBlock, NoMeasurementYetReadsStaleWithAgeNever) {
  gm::AxisSnapshot a;
  std::uint16_t b[reg::kStride];
  gm::encodeAxisBlock(a, 0, 5, 200, WordOrder::kHighFirst, b);
  EXPECT_EQ(b[reg::kStale], 1);
  EXPECT_EQ(gm::getU32(b + reg::kAgeMsU32, WordOrder::kHighFirst), gm::kAgeNever);
  EXPECT_EQ(b[reg::kStatus] & gonio::bus::kStatusOk, 0);
}

TEST(ModbusBlock, OkBitWithoutValidIsCleared) {
  auto a = freshSnapshot(1000);
  a.m.valid = false;
  std::uint16_t b[reg::kStride];
  gm::encodeAxisBlock(a, 0, 1000, 200, WordOrder::kHighFirst, b);
  EXPECT_EQ(b[reg::kStatus] & gonio::bus::kStatusOk, 0);
  EXPECT_EQ(b[reg::kValid], 0);
}

TEST(ModbusBlock, NanAngleHasTheNoValueMilliAngle) {
  auto a = freshSnapshot(1000);
  a.m.angle_deg = std::nan("");
  std::uint16_t b[reg::kStride];
  gm::encodeAxisBlock(a, 0, 1000, 200, WordOrder::kHighFirst, b);
  EXPECT_EQ(static_cast<std::int32_t>(gm::getU32(b + reg::kAngleMilliI32, WordOrder::kHighFirst)),
            gm::kNoMilliAngle);
}

TEST(ModbusWrite, SettingsRegistersBecomeCommands) {
  std::vector<gm::ModbusCommand> cmds;
  std::uint16_t v[5] = {1, 0xFFFF, 0, 0, 0};
  gm::putF32(v + 2, 4.25f, WordOrder::kHighFirst);
  ASSERT_EQ(gm::decodeHoldingWrite(reg::kStride + reg::kTareCommand, v, 5, 2, WordOrder::kHighFirst,
                                   &cmds),
            0);
  ASSERT_EQ(cmds.size(), 4u);
  EXPECT_EQ(cmds[0].kind, gm::CommandKind::kTare);
  EXPECT_EQ(cmds[0].axis, 1);
  EXPECT_EQ(cmds[1].kind, gm::CommandKind::kSetDirection);
  EXPECT_EQ(cmds[1].value, -1);
  EXPECT_EQ(cmds[2].kind, gm::CommandKind::kSetTareOffset);
  EXPECT_EQ(cmds[2].value, 4.25);
  EXPECT_EQ(cmds[3].kind, gm::CommandKind::kSetEnabled);
  EXPECT_EQ(cmds[3].value, 0);
}

TEST(ModbusWrite, ReadOnlyOrHalfFloatOrBadValueIsRefusedWhole) {
  std::vector<gm::ModbusCommand> cmds;
  std::uint16_t one = 1, five = 5;
  EXPECT_EQ(gm::decodeHoldingWrite(reg::kAngleF32, &one, 1, 1, WordOrder::kHighFirst, &cmds), 2);
  EXPECT_EQ(gm::decodeHoldingWrite(reg::kTareOffsetF32, &one, 1, 1, WordOrder::kHighFirst, &cmds),
            2);
  EXPECT_EQ(
      gm::decodeHoldingWrite(reg::kTareOffsetF32 + 1, &one, 1, 1, WordOrder::kHighFirst, &cmds), 2);
  EXPECT_EQ(gm::decodeHoldingWrite(reg::kDirection, &five, 1, 1, WordOrder::kHighFirst, &cmds), 3);
  EXPECT_EQ(gm::decodeHoldingWrite(reg::kStride + reg::kTareCommand, &one, 1, 1,
                                   WordOrder::kHighFirst, &cmds),
            2);
  std::uint16_t tare_then_bad[2] = {1, 7};  // tare ok, direction bad: nothing applies
  EXPECT_EQ(
      gm::decodeHoldingWrite(reg::kTareCommand, tare_then_bad, 2, 1, WordOrder::kHighFirst, &cmds),
      3);
  EXPECT_TRUE(cmds.empty());
}

TEST(ModbusRequest, LengthThatDisagreesWithTheFunctionIsIllegalValue) {
  const std::uint8_t short_read[] = {0x04, 0x00, 0x00, 0x00};
  EXPECT_EQ(gm::checkPdu(short_read, 4, 1, WordOrder::kHighFirst).exception, gm::kExIllegalValue);
  const std::uint8_t zero_count[] = {0x03, 0x00, 0x00, 0x00, 0x00};
  EXPECT_EQ(gm::checkPdu(zero_count, 5, 1, WordOrder::kHighFirst).exception, gm::kExIllegalValue);
  const std::uint8_t bad_bytes[] = {0x10, 0x00, 0x20, 0x00, 0x01, 0x04, 0x00, 0x01};
  EXPECT_EQ(gm::checkPdu(bad_bytes, 8, 1, WordOrder::kHighFirst).exception, gm::kExIllegalValue);
}

TEST(ModbusRequest, BeyondTheMapIsIllegalAddressAndUnknownFunctionIllegalFunction) {
  const std::uint8_t beyond[] = {0x04, 0x00, 0x3F, 0x00, 0x02};  // 63..64 with one axis
  EXPECT_EQ(gm::checkPdu(beyond, 5, 1, WordOrder::kHighFirst).exception, gm::kExIllegalAddress);
  const std::uint8_t coils[] = {0x01, 0x00, 0x00, 0x00, 0x01};
  EXPECT_EQ(gm::checkPdu(coils, 5, 1, WordOrder::kHighFirst).exception, gm::kExIllegalFunction);
  const std::uint8_t last[] = {0x03, 0x00, 0x00, 0x00, 0x40};  // the whole block
  const auto ok = gm::checkPdu(last, 5, 1, WordOrder::kHighFirst);
  EXPECT_EQ(ok.exception, 0);
  EXPECT_TRUE(ok.reads);
}

TEST(ModbusServerConfig, DefaultsAreValid) { EXPECT_EQ(gm::ModbusServerConfig{}.validate(), ""); }

TEST(ModbusServerConfig, ValidateNamesTheProblem) {
  gm::ModbusServerConfig c;
  c.transport = "udp";
  EXPECT_NE(c.validate().find("tcp"), std::string::npos);
  c = {};
  c.word_order = "BADC";
  EXPECT_NE(c.validate().find("word_order"), std::string::npos);
  c = {};
  c.tcp_address = "localhost:1502";
  EXPECT_NE(c.validate().find("IPv4"), std::string::npos);
  c = {};
  c.transport = "rtu";
  c.rtu_baud = 12345;
  EXPECT_NE(c.validate().find("baud"), std::string::npos);
  c.rtu_baud = 9600;
  c.rtu_parity = 'X';
  EXPECT_NE(c.validate().find("parity"), std::string::npos);
  c.rtu_parity = 'N';
  c.unit_id = 0;
  EXPECT_NE(c.validate().find("unit_id"), std::string::npos);
}
