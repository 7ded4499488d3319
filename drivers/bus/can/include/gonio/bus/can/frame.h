// One classic CAN 2.0 data frame, independent of any transport (no kernel
// headers here, so the encoder and its tests build where the kernel has no CAN).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace gonio::bus::can {

inline constexpr std::uint32_t kMaxStandardId = 0x7FF;       // 11 bit
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFF;  // 29 bit

struct CanFrame {
  std::uint32_t id = 0;   // 11-bit (extended == false) or 29-bit identifier, no flag bits
  bool extended = false;  // 29-bit identifier
  std::uint8_t dlc = 0;   // 0..8 data bytes
  std::array<std::uint8_t, 8> data{};  // bytes past dlc are zero

  bool operator==(const CanFrame&) const = default;
};

// The frames one measurement becomes: a bounded, allocation-free list
// (the encoder runs on the event loop for every measurement).
inline constexpr std::size_t kMaxFramesPerMeasurement = 4;
struct CanFrames {
  std::array<CanFrame, kMaxFramesPerMeasurement> frame{};
  std::size_t count = 0;
  const CanFrame* begin() const { return frame.data(); }
  const CanFrame* end() const { return frame.data() + count; }
  std::size_t size() const { return count; }
  bool empty() const { return count == 0; }
  const CanFrame& operator[](std::size_t i) const { return frame[i]; }
};

}  // namespace gonio::bus::can
