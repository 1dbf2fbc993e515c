#pragma once
/// @file
/// The one clock for measured durations: a monotonic steady clock (never wall time, which
/// jumps), and the seconds elapsed since a time point.

#include <chrono>

namespace kaboum {

using SteadyClock = std::chrono::steady_clock;

/// Seconds from `t0` to now on the steady clock.
inline double SecondsSince(SteadyClock::time_point t0) {
  return std::chrono::duration<double>(SteadyClock::now() - t0).count();
}

}  // namespace kaboum
