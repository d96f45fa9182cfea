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
#include "kernels/kernels.h"
#include "tests/common/fp_case.h"
#include "tests/common/gen_paths.h"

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

// Five tapes of the golden tape's sizes: the tape, its negation, the tape
// reversed, the negation reversed, the tape halved.
std::vector<NoiseTape> five_tapes(const NoiseTape& t) {
  std::vector<NoiseTape> v = three_tapes(t);
  v.push_back(v[1]);
  v.push_back(t);
  auto rev = [](std::vector<float>& x) { std::reverse(x.begin(), x.end()); };
  auto half = [](std::vector<float>& x) {
    for (float& f : x) f *= 0.5f;
  };
  rev(v[3].x_T), rev(v[3].eps_u), rev(v[3].eps_g), rev(v[3].eps);
  half(v[4].x_T), half(v[4].eps_u), half(v[4].eps_g), half(v[4].eps);
  return v;
}

// Under the sanitizers (the ASan+UBSan and TSan builds of tools/setup/
// test.sh, inside CI's time budget) the case below runs on the active ISA
// path only: on every path each plan is repeated 48 times per model, which
// took over 6 minutes under ASan. The release build runs every path.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kEveryIsa = false;
#else
constexpr bool kEveryIsa = true;
#endif

}  // namespace

// The K candidates' denoiser evaluations run together (DFP: every
// candidate's CFG branches in one call of each block, or the branches split
// over the team's members; DP: every candidate's agents): candidate i is
// still the single plan with tape i, bit for bit, on every ISA path the CPU
// has (the active one under the sanitizers, above), on 1 and 2 threads, with both CFG branches and with one (w = 0, w =
// 1: an odd number of groups on 2 threads for K = 5, an even one for K = 4),
// with and without guidance; K = 1 is plan() itself.
TEST_CASE("plan_candidates: the candidates decoded together are the single plans bit for bit, every ISA path, "
          "1 and 2 threads, DFP and DP") {
  const kernels::Isa before = kernels::active_isa();
  for (const std::string name : {"dfp_small", "dp_small"}) {
    CAPTURE(name);
    auto model = test::load_case(name);
    const Config& c = model->config();
    const Scene scene = Scene::from_npz(test::data(name + "/scene_1.npz"), c);
    const std::vector<NoiseTape> tapes = five_tapes(test::noise_tape(name));
    StopGuidance stop(3.0);
    for (int k = 0; k < kernels::kIsaCount; ++k) {
      const auto isa = kernels::Isa(k);
      if (!kernels::isa_supported(isa)) continue;
      if (!kEveryIsa && isa != before) continue;
      const std::string isa_str = kernels::isa_name(isa);
      CAPTURE(isa_str);
      kernels::force_isa(isa);
      for (const int threads : {1, 2}) {
        CAPTURE(threads);
        PlannerOptions po;
        po.threads = threads;
        po.max_candidates = 5;
        Planner planner(model, po);
        CHECK(test::is_kernel_path_of(planner.kernel_path(), isa));
        const std::vector<float> weights = c.arch == Arch::dfp ? std::vector<float>{0.5f, 0.0f, 1.0f} : std::vector<float>{0.5f};
        for (const float w : weights) {
          CAPTURE(w);
          for (const bool guided : {false, true}) {
            CAPTURE(guided);
            PlanOptions o;
            o.cfg_weight = w;
            if (guided) o.guidance = {&stop};
            std::vector<Plan> single(tapes.size());
            for (std::size_t i = 0; i < tapes.size(); ++i) {
              PlanOptions s = o;
              s.noise = &tapes[i];
              planner.plan(scene, s, single[i]);
            }
            for (const int K : {5, 4, 1}) {
              CAPTURE(K);
              Candidates cands;
              CandidateOptions co;
              co.tapes = tapes.data();
              planner.plan_candidates(scene, K, o, cands, co);
              REQUIRE(cands.plans.size() == std::size_t(K));
              for (int i = 0; i < K; ++i) {
                CAPTURE(i);
                CHECK(same_bits(cands.plans[std::size_t(i)], single[std::size_t(i)]));
                REQUIRE(cands.plans[std::size_t(i)].guidance.size() == (guided ? 1u : 0u));
                if (guided)
                  CHECK(cands.plans[std::size_t(i)].guidance[0].calls == single[std::size_t(i)].guidance[0].calls);
              }
            }
          }
        }
      }
    }
  }
  kernels::force_isa(before);
}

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
    PlannerOptions po;
    po.max_candidates = 4;
    Planner planner(model, po);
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
  PlannerOptions po;
  po.max_candidates = 4;
  Planner planner(model, po);
  CHECK(planner.max_candidates() == 4);
  Candidates cands;
  CHECK_THROWS_WITH(planner.plan_candidates(scene, 0, {}, cands),
                    "plan_candidates: K = 0, expected 1 .. 4 (PlannerOptions::max_candidates)");
  CHECK_THROWS_WITH(planner.plan_candidates(scene, 5, {}, cands),
                    "plan_candidates: K = 5, expected 1 .. 4 (PlannerOptions::max_candidates)");
  // The default planner: plan() alone.
  Planner one(model);
  CHECK(one.max_candidates() == 1);
  CHECK_THROWS_WITH(one.plan_candidates(scene, 2, {}, cands),
                    "plan_candidates: K = 2, expected 1 .. 1 (PlannerOptions::max_candidates)");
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
  // A tape of the wrong size, named with its candidate; the plans are left as they were.
  std::vector<NoiseTape> tapes(3, tape);
  CandidateOptions co;
  co.tapes = tapes.data();
  planner.plan_candidates(scene, 3, {}, cands, co);
  const std::vector<TrajectoryPoint> first = cands.plans[0].ego;
  tapes[2].x_T.pop_back();
  CHECK_THROWS_WITH(planner.plan_candidates(scene, 3, {}, cands, co),
                    ("plan_candidates: CandidateOptions::tapes[2]: noise tape: 'x_T' has " +
                     std::to_string(tape.x_T.size() - 1) + " values, expected " + std::to_string(tape.x_T.size()))
                        .c_str());
  CHECK(std::memcmp(cands.plans[0].ego.data(), first.data(), first.size() * sizeof(TrajectoryPoint)) == 0);
  // max_candidates out of range; and its buffers are counted before any is allocated.
  for (const int bad : {0, 65}) {
    PlannerOptions b;
    b.max_candidates = bad;
    CHECK_THROWS_WITH(Planner(model, b),
                      ("Planner: max_candidates = " + std::to_string(bad) + ", expected 1 .. 64").c_str());
  }
  PlannerOptions small;
  small.max_buffer_bytes = std::size_t(4) << 20;
  std::string one_plan, many;
  try {
    Planner p(model, small);
  } catch (const Error& e) {
    one_plan = e.what();
  }
  small.max_candidates = 64;
  try {
    Planner p(model, small);
  } catch (const Error& e) {
    many = e.what();
  }
  CAPTURE(one_plan);
  CAPTURE(many);
  CHECK(one_plan.empty());  // dfp_small: 1.7 MiB as one plan's buffers, 12.4 MiB for 64 candidates
  CHECK(many.find("2 threads, max_steps 20, max_candidates 64) needs ") != std::string::npos);
  CHECK(many.find("more than the limit of 4194304 bytes (PlannerOptions::max_buffer_bytes)") != std::string::npos);
}
