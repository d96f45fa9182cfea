// dfp-soak's memory verdict: a leak (growth that goes on) told from a
// one-time step. Resident pages are sampled after the warm-up (rss0), at
// every tenth of the measured plans (samples[0 .. n)) and at the end. The
// first tenth's sample is the baseline: whatever a first pass through the
// measured loop maps once (a library's text page and, with the kernel's
// fault-around, its cached neighbours) is the step, reported and bounded
// loosely; growth after it, at any later sample or at the end, is the leak
// check, bounded tightly. Pure, so tests/tools/test_bench.cpp checks it on
// synthetic samples.
#pragma once

#include <algorithm>

namespace dfp::soak {

struct MemoryVerdict {
  long base = 0;    // the baseline: the first tenth's sample (rss0 without samples)
  long step = 0;    // base - rss0: what the first tenth added once
  long growth = 0;  // end - base
  long peak = 0;    // the largest of the later samples and the end, minus base
  bool grows = false;      // growth or peak above the tolerance: a leak
  bool step_large = false; // the step above its own tolerance
  bool ok() const { return !grows && !step_large; }
};

inline MemoryVerdict memory_verdict(long rss0, const long* samples, int n, long rss_end, long tolerance,
                                    long step_tolerance) {
  MemoryVerdict v;
  v.base = n > 0 ? samples[0] : rss0;
  v.step = v.base - rss0;
  v.growth = rss_end - v.base;
  long top = rss_end;
  for (int k = 1; k < n; ++k) top = std::max(top, samples[k]);
  v.peak = top - v.base;
  v.grows = rss0 <= 0 || v.growth > tolerance || v.peak > tolerance;
  v.step_large = v.step > step_tolerance;
  return v;
}

}  // namespace dfp::soak
