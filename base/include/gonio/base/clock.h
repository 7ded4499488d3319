// The clocks gonio reads, as signed 64-bit nanoseconds (int64 ns last until 2262).
// Every time stamp and deadline in the programs is one of these; one clock per
// quantity, named at the call: monotonic for intervals, waits and stamps compared
// across threads, realtime only for wall-clock stamps written out, thread CPU time
// for benchmarks on a shared machine.
#pragma once

#include <time.h>

#include <cstdint>

namespace gonio::base {

// Nanoseconds of the POSIX clock `id` (CLOCK_MONOTONIC, CLOCK_REALTIME, ...).
inline std::int64_t clockNs(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return std::int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
}

// CLOCK_MONOTONIC: never steps. libstdc++'s std::chrono::steady_clock is this clock,
// so its time points and these nanoseconds can be compared.
inline std::int64_t monotonicNs() { return clockNs(CLOCK_MONOTONIC); }

// CLOCK_REALTIME: wall-clock time since the Unix epoch; may step (NTP, an operator).
inline std::int64_t realtimeNs() { return clockNs(CLOCK_REALTIME); }

// CLOCK_THREAD_CPUTIME_ID: CPU time of the calling thread. On a loaded machine wall
// time also counts other processes' slices; this does not.
inline std::int64_t threadCpuNs() { return clockNs(CLOCK_THREAD_CPUTIME_ID); }

}  // namespace gonio::base
