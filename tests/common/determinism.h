// 1 against 2 threads, bit for bit (tests/runtime/test_determinism.cpp,
// test_fp_golden.cpp): every output point, on plans the second thread ran in.
#pragma once

#include <doctest/doctest.h>

#include <cstring>
#include <vector>

#include <dfp/planner.h>

namespace dfp::test {

// Every output of a plan: the ego's normalised points, its de-normalised
// points (t, x, y, cos, sin, heading) and every predicted neighbour's (DP).
inline std::vector<float> every_point(const Plan& p) {
  std::vector<float> v = p.ego_norm;
  auto add = [&](const std::vector<TrajectoryPoint>& traj) {
    for (const auto& q : traj) v.insert(v.end(), {q.t, q.x, q.y, q.cos_h, q.sin_h, q.heading});
  };
  add(p.ego);
  for (const auto& n : p.neighbors) add(n);
  return v;
}

inline bool same_bits(const Plan& a, const Plan& b) {
  const std::vector<float> x = every_point(a), y = every_point(b);
  return a.neighbors.size() == b.neighbors.size() && x.size() == y.size() &&
         std::memcmp(x.data(), y.data(), x.size() * sizeof(float)) == 0;
}

// A plan of the 2-thread planner `two` for which its second member
// demonstrably ran: the member's slice count (Team::slices_run, counted by
// the member itself after each slice it ran) rose during that very plan.
// Slices go to whichever member claims them first, so on a loaded machine
// the caller may take every slice of one plan: plan again, up to 20 times,
// each plan compared with `want` (the 1-thread plan) over every point.
inline void check_two_threads(Planner& two, const Scene& scene, const PlanOptions& o, const Plan& want) {
  REQUIRE(two.threads() == 2);
  Plan got;
  bool member_ran = false;
  for (int tries = 0; tries < 20 && !member_ran; ++tries) {
    const std::uint64_t before = two.slices_run(1);
    two.plan(scene, o, got);
    member_ran = two.slices_run(1) > before;
    CHECK(same_bits(got, want));
  }
  CHECK_MESSAGE(member_ran, "the second thread ran no slice of any of 20 plans");
}

}  // namespace dfp::test
