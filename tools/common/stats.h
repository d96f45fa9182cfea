// The one definition of a latency percentile and summary for every tool
// (dfp-bench, dfp-plan --repeat, dfp-soak, dfp-batch): linear interpolation
// between order statistics, numpy's default ("linear", Hyndman and Fan's
// type 7), so "p99" means the same number in every report.
#pragma once

#include <cstddef>
#include <vector>

namespace dfp::stats {

// The p-th percentile (p in [0, 100], clamped) of ascending `sorted`: the
// value at position p / 100 * (n - 1), linear between its neighbours. 0 when
// `sorted` is empty.
double percentile(const std::vector<double>& sorted, double p);
// The same of unsorted samples (sorts a copy).
double percentile_of(std::vector<double> samples, double p);

struct Summary {
  std::size_t n = 0;
  double min = 0, p50 = 0, p90 = 0, p99 = 0, max = 0, mean = 0;
  double stddev = 0;  // sample standard deviation (n - 1); 0 for n < 2
};
// Zeros for no samples.
Summary summarize(std::vector<double> samples);

}  // namespace dfp::stats
