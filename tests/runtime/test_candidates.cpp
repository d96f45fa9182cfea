// Planner::plan_candidates (include/dfp/planner.h): K trajectories from one
// encoding. Candidate i with tape i (or seed s + i) is bit for bit the single
// plan with that tape (seed), on every architecture, with and without
// guidance; the scorer picks the index; bad arguments are named errors.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "tests/common/cases.h"
#include "tests/common/fp_case.h"

using namespace dfp;

namespace {

std::shared_ptr<const Model> golden_model(const std::string& name) {
  return name == "fp_small" ? test::fp_model(test::fp_config()) : test::load_case(name);
}

bool same_bits(const Plan& a, const Plan& b) {
  auto eq = [](const std::vector<TrajectoryPoint>& x, const std::vector<TrajectoryPoint>& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(TrajectoryPoint)) == 0;
  };
  if (!eq(a.ego, b.ego) || a.neighbors.size() != b.neighbors.size() || a.ego_norm != b.ego_norm) return false;
  for (std::size_t i = 0; i < a.neighbors.size(); ++i)
    if (!eq(a.neighbors[i], b.neighbors[i])) return false;
  return true;
}

// Three tapes of the golden tape's sizes: the tape, its negation, the tape reversed.
std::vector<NoiseTape> three_tapes(const NoiseTape& t) {
  std::vector<NoiseTape> v(3, t);
  auto neg = [](std::vector<float>& x) {
    for (float& f : x) f = -f;
  };
  auto rev = [](std::vector<float>& x) { std::reverse(x.begin(), x.end()); };
  neg(v[1].x_T), neg(v[1].eps_u), neg(v[1].eps_g), neg(v[1].eps);
  rev(v[2].x_T), rev(v[2].eps_u), rev(v[2].eps_g), rev(v[2].eps);
  return v;
}

// The candidate whose last point is farthest to the left scores best.
double leftmost(const Plan& p, int, void* calls) {
  ++*static_cast<int*>(calls);
  return p.ego.back().y;
}

}  // namespace

TEST_CASE("plan_candidates: candidate i with tape i, or with seed s + i, is the single plan with it bit for bit, "
          "every architecture, with and without guidance; the scorer picks the index") {
  for (const std::string name : {"dfp_small", "dp_small", "fp_small"}) {
    CAPTURE(name);
    auto model = golden_model(name);
    const Config& c = model->config();
    Scene scene = Scene::from_npz(test::data(name + "/scene_1.npz"), c);
    if (c.arch == Arch::fp) {  // for stop: the ego's speed
      std::vector<float> ego(kEgoFeatures, 0.0f);
      ego[2] = 1, ego[4] = 5;
      scene.set("ego_current_state", ego, {kEgoFeatures});
    }
    const std::vector<NoiseTape> tapes = three_tapes(test::noise_tape(name));
    Planner planner(model);
    StopGuidance stop(3.0);
    for (const bool guided : {false, true}) {
      CAPTURE(guided);
      PlanOptions o;
      if (guided) o.guidance = {&stop};
      Candidates cands;
      CandidateOptions co;
      co.tapes = tapes.data();
      planner.plan_candidates(scene, 3, o, cands, co);
      REQUIRE(cands.plans.size() == 3);
      CHECK(cands.chosen == 0);
      CHECK(cands.scores.empty());
      for (int i = 0; i < 3; ++i) {
        CAPTURE(i);
        PlanOptions single = o;
        single.noise = &tapes[std::size_t(i)];
        const Plan p = planner.plan(scene, single);
        CHECK(same_bits(cands.plans[std::size_t(i)], p));
        CHECK(cands.plans[std::size_t(i)].guidance.size() == (guided ? 1u : 0u));
      }
      CHECK(!same_bits(cands.plans[0], cands.plans[1]));  // the tapes differ, so do the plans
      // Seeds s + i, and a scorer.
      o.seed = 40;
      int calls = 0;
      CandidateOptions scored;
      scored.score = leftmost;
      scored.user = &calls;
      PhaseTimes prof;
      o.profile = &prof;
      planner.plan_candidates(scene, 4, o, cands, scored);
      CHECK(calls == 4);
      REQUIRE(cands.scores.size() == 4);
      int best = 0;
      for (int i = 0; i < 4; ++i) {
        CAPTURE(i);
        PlanOptions single = o;
        single.profile = nullptr;
        single.seed = 40 + std::uint64_t(i);
        const Plan p = planner.plan(scene, single);
        CHECK(same_bits(cands.plans[std::size_t(i)], p));
        CHECK(cands.scores[std::size_t(i)] == double(p.ego.back().y));
        if (p.ego.back().y > cands.plans[std::size_t(best)].ego.back().y) best = i;
      }
      CHECK(cands.chosen == best);
      // The phases: the denoiser calls of one plan, each the sum over the candidates.
      CHECK(prof.calls == (c.arch == Arch::fp ? 2 * c.sampler.steps : c.sampler.steps + 1));
      CHECK(prof.total > 0);
    }
  }
}

TEST_CASE("plan_candidates: bad arguments are named errors") {
  auto model = test::load_case("dfp_small");
  const Scene scene = Scene::from_npz(test::data("dfp_small/scene_1.npz"), model->config());
  Planner planner(model);
  Candidates cands;
  CHECK_THROWS_WITH(planner.plan_candidates(scene, 0, {}, cands), "plan_candidates: K = 0, expected 1 .. 64");
  CHECK_THROWS_WITH(planner.plan_candidates(scene, 65, {}, cands), "plan_candidates: K = 65, expected 1 .. 64");
  const NoiseTape tape = test::noise_tape("dfp_small");
  PlanOptions o;
  o.noise = &tape;
  CHECK_THROWS_WITH(planner.plan_candidates(scene, 2, o, cands),
                    "plan_candidates: PlanOptions::noise is not taken: give CandidateOptions::tapes, one per candidate");
  Trace trace;
  PlanOptions t;
  t.trace = &trace;
  CHECK_THROWS_WITH(planner.plan_candidates(scene, 2, t, cands),
                    "plan_candidates: PlanOptions::trace is not taken (trace a single plan)");
}
