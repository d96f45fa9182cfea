// The sampler's arithmetic (MODEL.md section 5): the VP-linear noise
// schedule, the logSNR time grid, the DPM-Solver++ (2M) update, the seeded
// Gaussian generator and the stitching of overlapping chunks. Every schedule
// scalar is computed in double precision.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "model/config.h"

namespace dfp {

struct Schedule {
  static constexpr double kBeta0 = 0.1, kBeta1 = 20.0;

  // Grid g_0 .. g_steps from t_max to t_0, uniform in lambda; eval_t is the
  // time of each of the steps + 1 model calls (g_0 .. g_{steps-1}, then t_0).
  Schedule() = default;
  Schedule(double t_max, double t_0, int steps) { reset(t_max, t_0, steps); }
  // Recomputes the grid; allocates only when steps exceeds every earlier one.
  void reset(double t_max, double t_0, int steps);

  static double log_alpha(double t) { return -0.25 * t * t * (kBeta1 - kBeta0) - 0.5 * t * kBeta0; }
  static double alpha(double t);
  static double sigma(double t);
  static double lambda(double t);
  static double inverse_lambda(double l);

  // x <- DPM-Solver++ update from the newest grid point t0 (x0 prediction
  // m0) to t; order 2 also uses the previous point t1 (m1). n floats.
  void update(int order, double t0, double t1, double t, const float* m0, const float* m1, float* x,
              std::size_t n) const;

  std::vector<double> grid, eval_t;
};

// n standard normal floats of stream `stream` of `seed`: the same values on
// every platform, thread count and ISA.
void gaussian(std::uint64_t seed, std::uint64_t stream, std::size_t n, float* out);

// DFP: N_F future chunks [N_F][L][4] -> F points [F][4], overlapping
// chunks (stride < L) feathered as MODEL.md section 5 says.
void stitch(const Config& c, const float* chunks, float* points);

}  // namespace dfp
