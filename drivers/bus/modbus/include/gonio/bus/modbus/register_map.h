// The Modbus register map of gonio (config/modbus-map.md is the user's copy;
// keep both in step). Pure functions: no I/O, no clocks, no threads, so the
// map is tested without a server.
//
// Each axis has one block of kStride registers at address axis * kStride
// (0-based PDU addresses). Input registers (FC 4) and holding registers
// (FC 3) hold the same block: the read-only values are mirrored in the holding
// registers for clients that read only FC 3; only the settings registers
// (kTareCommand .. kEnable) are writable, and only as holding registers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gonio/bus/measurement.h"

namespace gonio::bus::modbus {

// Order of the 16-bit words of every multi-register value (float32, int32,
// u32, u64). Bytes inside a word are always big-endian (Modbus).
enum class WordOrder {
  kHighFirst,  // "ABCD": most significant word at the lower address (default)
  kLowFirst,   // "CDAB": least significant word at the lower address
};

// Register offsets inside an axis block; the comment gives registers and type.
namespace reg {
inline constexpr int kStride = 64;            // registers per axis block
inline constexpr int kAngleF32 = 0;           // 2, float32, deg
inline constexpr int kAngleMilliI32 = 2;      // 2, int32, 0.001 deg (INT32_MIN: no value)
inline constexpr int kRateF32 = 4;            // 2, float32, deg/s (NaN unless kRateValid)
inline constexpr int kSigmaF32 = 6;           // 2, float32, deg
inline constexpr int kStatus = 8;             // 1, u16, StatusBit mask (stale added at read time)
inline constexpr int kPoints = 9;             // 1, u16, corners used
inline constexpr int kCounterU32 = 10;        // 2, u32, published-measurement counter
inline constexpr int kSequenceU64 = 12;       // 4, u64, camera frame sequence
inline constexpr int kAgeMsU32 = 16;          // 2, u32, ms since capture, at read time
inline constexpr int kStale = 18;             // 1, u16, 1 = do not trust the angle
inline constexpr int kValid = 19;             // 1, u16, 1 = angle valid and fresh (status ok)
inline constexpr int kCaptureWallUsU64 = 20;  // 4, u64, capture CLOCK_REALTIME, us since 1970
inline constexpr int kAxis = 24;              // 1, u16, axis index (= block number)
inline constexpr int kStaleTimeoutMs = 25;    // 1, u16, the server's stale timeout
inline constexpr int kCommandsAccepted = 26;  // 1, u16, accepted writes to this block (wraps)
inline constexpr int kRateValid = 27;         // 1, u16, 1 = rate known and the angle ok
inline constexpr int kRateSigmaF32 = 28;      // 2, float32, deg/s, 1-sigma of the rate (NaN
                                              // unless kRateValid)
// 28..31 reserved (read 0)
inline constexpr int kTareCommand = 32;    // 1, u16, write 1 = zero here (reads 0)
inline constexpr int kDirection = 33;      // 1, int16, +1 / -1
inline constexpr int kTareOffsetF32 = 34;  // 2, float32, deg: the zero offset in effect
inline constexpr int kEnable = 36;         // 1, u16, 1 = measure, 0 = disabled
inline constexpr int kUsed = 37;           // registers in use; kUsed..kStride-1 read 0
}  // namespace reg

inline constexpr std::uint32_t kAgeNever = 0xFFFFFFFFu;   // age before any measurement
inline constexpr std::int32_t kNoMilliAngle = INT32_MIN;  // int32 angle of a NaN angle

// Settings of one axis as the daemon has them in effect (reflected in the
// readable registers).
struct AxisSettings {
  double tare_offset_deg = 0;  // zero offset (the raw angle that reads 0)
  int direction = 1;           // +1 or -1
  bool enabled = true;
};

// What the client asked for by writing holding registers; the daemon applies
// it and may report the result with ModbusServer::setAxisSettings().
enum class CommandKind {
  kTare,           // zero here: the current angle becomes 0
  kSetTareOffset,  // value = offset, deg
  kSetDirection,   // value = +1 or -1
  kSetEnabled,     // value = 1 or 0
};

struct ModbusCommand {
  int axis = 0;
  CommandKind kind = CommandKind::kTare;
  double value = 0;
};

std::string toString(CommandKind kind);

// One axis as the register encoder sees it.
struct AxisSnapshot {
  bool has_measurement = false;  // update() was called at least once
  Measurement m;
  std::int64_t t_update_mono_ns = 0;  // CLOCK_MONOTONIC of the update() call
  AxisSettings settings;
  std::uint16_t commands_accepted = 0;
};

// Word packing (out / in: 2 or 4 registers).
void putU32(std::uint16_t* out, std::uint32_t v, WordOrder order);
std::uint32_t getU32(const std::uint16_t* in, WordOrder order);
void putF32(std::uint16_t* out, float v, WordOrder order);
float getF32(const std::uint16_t* in, WordOrder order);
void putU64(std::uint16_t* out, std::uint64_t v, WordOrder order);
std::uint64_t getU64(const std::uint16_t* in, WordOrder order);

// Age of the axis' last measurement at now_mono_ns, ms, saturating; kAgeNever
// before the first one. Measured from the capture time (t_capture_mono_ns),
// else from t_result_mono_ns, else from the update() call.
std::uint32_t ageMs(const AxisSnapshot& a, std::int64_t now_mono_ns);

// Fills block[0 .. reg::kStride) for one axis at read time. A measurement
// older than stale_timeout_ms (or none) gets kStatusStale and loses kStatusOk;
// so does one with a fault bit or without valid. The rate is NaN and
// kRateValid 0 unless the angle is ok and m.rate_valid.
void encodeAxisBlock(const AxisSnapshot& a, int axis, std::int64_t now_mono_ns,
                     int stale_timeout_ms, WordOrder order, std::uint16_t* block);

// Decodes a write of `count` holding registers starting at `address` into
// commands (appended to *out). Returns 0, or the Modbus exception code:
// 2 (illegal data address) for a register that is not writable or half a
// float, 3 (illegal data value) for a value out of range.
int decodeHoldingWrite(int address, const std::uint16_t* values, int count, int num_axes,
                       WordOrder order, std::vector<ModbusCommand>* out);

}  // namespace gonio::bus::modbus
