// goniod's one time type: nanoseconds of CLOCK_MONOTONIC. The clock is
// gonio/base/clock.h's; monoNs() is the name goniod's code reads it by.
#pragma once

#include <cstdint>

#include "gonio/base/clock.h"

namespace gonio::daemon {

inline std::int64_t monoNs() { return base::monotonicNs(); }

}  // namespace gonio::daemon
