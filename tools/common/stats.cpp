#include "tools/common/stats.h"

#include <algorithm>
#include <cmath>

namespace dfp::stats {

double percentile(const std::vector<double>& s, double p) {
  if (s.empty()) return 0;
  const double pos = std::clamp(p, 0.0, 100.0) / 100.0 * double(s.size() - 1);
  const std::size_t i = std::size_t(pos);
  if (i + 1 >= s.size()) return s.back();
  return s[i] + (pos - double(i)) * (s[i + 1] - s[i]);
}

double percentile_of(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return percentile(v, p);
}

Summary summarize(std::vector<double> v) {
  Summary st;
  st.n = v.size();
  if (v.empty()) return st;
  std::sort(v.begin(), v.end());
  st.min = v.front();
  st.max = v.back();
  st.p50 = percentile(v, 50);
  st.p90 = percentile(v, 90);
  st.p99 = percentile(v, 99);
  double sum = 0;
  for (double x : v) sum += x;
  st.mean = sum / double(v.size());
  double ss = 0;
  for (double x : v) ss += (x - st.mean) * (x - st.mean);
  st.stddev = v.size() > 1 ? std::sqrt(ss / double(v.size() - 1)) : 0;
  return st;
}

}  // namespace dfp::stats
