#include "runtime/core/input_checks.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <dfp/error.h>
#include "model/values.h"
#include <dfp/scene.h>

namespace dfp {

namespace {

// `note` follows the entry's name (Flow Planner's: the upstream name of x_T).
void check_entry(const std::vector<float>& v, std::size_t n, const char* name, const char* note = "") {
  if (v.size() != n)
    throw Error(std::string("noise tape: '") + name + "'" + note + " has " + std::to_string(v.size()) +
                " values, expected " + std::to_string(n));
  // The message names the entry; the prefix is built only on failure.
  try {
    check_values(v.data(), v.size(), kMaxAbsNoise, "");
  } catch (const Error& e) {
    throw Error(std::string("noise tape: '") + name + "'" + note + e.what());
  }
}

}  // namespace

io::ReadLimits scene_read_limits(const Config& c) {
  io::ReadLimits l;
  l.max_bytes = 0;
  for (const auto& k : observation_keys(c.arch)) {
    l.only.push_back(k.key);
    std::uint64_t n = 1;
    for (std::int64_t d : scene_shape(c, k.key)) n *= std::uint64_t(d);  // sizes within their limits
    l.max_bytes += 10000 + 128 + 8 * n;
  }
  return l;
}

void check_noise_tape(const Config& c, int steps, const NoiseTape& tape) {
  const std::size_t tok = std::size_t(c.token_dim());
  if (c.arch == Arch::dfp) {
    const std::size_t NH = std::size_t(c.history_chunks()), NF = std::size_t(c.future_chunks());
    check_entry(tape.x_T, NF * tok, "x_T");
    check_entry(tape.eps_u, std::size_t(steps + 1) * NH * tok, "eps_u");
    check_entry(tape.eps_g, std::size_t(steps + 1) * NH * tok, "eps_g");
  } else if (c.arch == Arch::fp) {
    // x_init [K, L, 4], unscaled; the ODE draws no other noise (FLOW_PLANNER.md 5).
    check_entry(tape.x_T, std::size_t(c.fp_chunks()) * tok, "x_T", " (Flow Planner's x_init)");
  } else {
    check_entry(tape.eps, std::size_t(c.dp_agents()) * std::size_t(c.future_len) * 4, "eps");
  }
}

void check_plan_inputs(const Config& c, int steps, float cfg_weight, float history_anneal_beta, float init_noise_std,
                       const NoiseTape* tape) {
  check_sampler(cfg_weight, history_anneal_beta, init_noise_std, "plan");
  if (tape) check_noise_tape(c, steps, *tape);
}

void check_plan_output(const Plan& plan) {
  // agent 0: the ego; p > 0: plan.neighbors[p - 1].
  for (std::size_t agent = 0; agent <= plan.neighbors.size(); ++agent) {
    const std::vector<TrajectoryPoint>& pts = agent == 0 ? plan.ego : plan.neighbors[agent - 1];
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const TrajectoryPoint& q = pts[i];
      if (std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.cos_h) && std::isfinite(q.sin_h)) continue;
      char b[200];
      if (agent == 0)
        std::snprintf(b, sizeof b, "ego point %zu", i);
      else
        std::snprintf(b, sizeof b, "neighbour %zu point %zu", agent, i);
      char v[200];
      std::snprintf(v, sizeof v, ": x = %g, y = %g, cos = %g, sin = %g", double(q.x), double(q.y), double(q.cos_h),
                    double(q.sin_h));
      throw Error(std::string("plan: the network's output is not finite (") + b + v + "): no plan");
    }
  }
}

}  // namespace dfp
