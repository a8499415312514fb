// What the benchmarks measure with: medians, process CPU time and peak memory. CPU time (user +
// system, all threads) matters on a shared machine: CPU / wall over a timed section shows how
// many cores the work really had.
#pragma once

#include <sys/resource.h>

#include <algorithm>
#include <vector>

#include "core/stats.h"

namespace facecap::bench {

// The median of the runs: core/stats.h's (the mean of the middle pair for an even count).
using facecap::Median;

inline double CpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
         1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// Peak resident memory of the process so far, MiB (ru_maxrss is in KiB on Linux).
inline double PeakRssMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

}  // namespace facecap::bench
