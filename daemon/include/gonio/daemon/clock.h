// goniod's one time type: nanoseconds of a named clock (CLOCK_MONOTONIC).
#pragma once

#include <time.h>

#include <cstdint>

namespace gonio::daemon {

inline std::int64_t monoNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
}

}  // namespace gonio::daemon
