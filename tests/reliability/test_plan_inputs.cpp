// The values a plan is given besides the scene: sampler parameters out of
// their ranges and noise tapes with NaN, Inf or absurd values are errors
// naming the value, its index and the range; the planner stays usable.
// Flow Planner's plans get the same checks as DFP's and DP's.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <optional>

#include "model/values.h"
#include "runtime/core/input_checks.h"
#include "tests/common/fp_case.h"

using namespace dfp;

namespace {

std::string g9(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

std::string plan_error(Planner& p, const Scene& s, const PlanOptions& o) {
  try {
    Plan out;
    p.plan(s, o, out);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

bool same_bits(const Plan& a, const Plan& b) {
  return a.ego_norm.size() == b.ego_norm.size() &&
         std::memcmp(a.ego_norm.data(), b.ego_norm.data(), a.ego_norm.size() * sizeof(float)) == 0;
}

PlannerOptions one_thread() {
  PlannerOptions po;
  po.threads = 1;
  return po;
}

// Flow Planner's golden case: a one-thread planner and scene 0.
struct FpCase {
  Config c = test::fp_config();
  Planner planner{test::fp_model(c), one_thread()};
  Scene scene = Scene::from_npz(test::data("fp_small/scene_0.npz"), c);
};

}  // namespace

TEST_CASE("sampler parameters outside their ranges are refused, naming the parameter and the range") {
  auto model = test::load_case("dfp_small");
  PlannerOptions po;
  po.threads = 1;
  Planner p(model, po);
  const Scene s = Scene::from_npz(test::data("dfp_small/scene_0.npz"), model->config());
  struct Case {
    float w, beta, sigma;
    std::string error;
  } cases[] = {
      {0.2f, -1e30f, 0.5f, "plan: history_anneal_beta = " + g9(-1e30f) + ": expected 0 .. 100"},
      {0.2f, NAN, 0.5f, "plan: history_anneal_beta = nan: expected 0 .. 100"},
      {0.2f, -0.5f, 0.5f, "plan: history_anneal_beta = -0.5: expected 0 .. 100"},
      {1e30f, 2.0f, 0.5f, "plan: cfg_weight = " + g9(1e30f) + ": expected -10 .. 10"},
      {INFINITY, 2.0f, 0.5f, "plan: cfg_weight = inf: expected -10 .. 10"},
      {0.2f, 2.0f, -1.0f, "plan: init_noise_std = -1: expected 0 .. 10"},
      {0.2f, 2.0f, 1e20f, "plan: init_noise_std = " + g9(1e20f) + ": expected 0 .. 10"},
  };
  PlanOptions good;
  good.seed = 5;
  const Plan before = p.plan(s, good);
  for (const Case& c : cases) {
    PlanOptions o = good;
    o.cfg_weight = c.w, o.history_anneal_beta = c.beta, o.init_noise_std = c.sigma;
    CHECK(plan_error(p, s, o) == c.error);
  }
  // The ends of the ranges plan, and a refused plan leaves the planner as it was.
  for (float beta : {0.0f, 100.0f}) {
    PlanOptions o = good;
    o.history_anneal_beta = beta;
    o.cfg_weight = 10.0f;
    o.init_noise_std = 0.0f;
    CHECK(plan_error(p, s, o) == "no error");
  }
  CHECK(same_bits(p.plan(s, good), before));
}

TEST_CASE("a noise tape with NaN, Inf or absurd values is refused, naming the entry and the index") {
  auto model = test::load_case("dfp_small");
  PlannerOptions po;
  po.threads = 1;
  Planner p(model, po);
  const Scene s = Scene::from_npz(test::data("dfp_small/scene_0.npz"), model->config());
  const NoiseTape good = test::noise_tape("dfp_small");
  PlanOptions o;
  o.noise = &good;
  const Plan before = p.plan(s, o);
  auto with = [&](std::vector<float> NoiseTape::*entry, std::size_t i, float v) {
    NoiseTape t = good;
    (t.*entry)[i] = v;
    PlanOptions ot = o;
    ot.noise = &t;
    return plan_error(p, s, ot);
  };
  CHECK(with(&NoiseTape::x_T, 3, NAN) == "noise tape: 'x_T' value nan at flat index 3 is not finite");
  CHECK(with(&NoiseTape::eps_u, 879, INFINITY) == "noise tape: 'eps_u' value inf at flat index 879 is not finite");
  CHECK(with(&NoiseTape::eps_g, 0, -2e3f) == "noise tape: 'eps_g' value -2000 at flat index 0: expected |value| <= 1000");
  CHECK(with(&NoiseTape::eps_g, 0, 9.5f) == "no error");  // a rare but possible N(0, 1) sample
  CHECK(same_bits(p.plan(s, o), before));
  // DP's tape.
  auto dp = test::load_case("dp_small");
  Planner q(dp, po);
  const Scene ds = Scene::from_npz(test::data("dp_small/scene_0.npz"), dp->config());
  NoiseTape t = test::noise_tape("dp_small");
  t.eps[7] = NAN;
  PlanOptions od;
  od.noise = &t;
  CHECK(plan_error(q, ds, od) == "noise tape: 'eps' value nan at flat index 7 is not finite");
}

TEST_CASE("check_noise_tape checks a tape without a planner (dfp-plan names the file with it)") {
  const Config c = read_args_json(test::data("dfp_small/args.json"));
  NoiseTape t = test::noise_tape("dfp_small");
  CHECK_NOTHROW(check_noise_tape(c, 10, t));
  CHECK_THROWS_WITH_AS(check_noise_tape(c, 9, t), "noise tape: 'eps_u' has 880 values, expected 800", Error);
}

TEST_CASE("Flow Planner: a noise tape with NaN, Inf, absurd values or of the wrong size is refused, naming x_T") {
  FpCase k;
  const Config& c = k.c;
  Planner& p = k.planner;
  const Scene& s = k.scene;
  const NoiseTape good = test::noise_tape("fp_small");
  REQUIRE(good.x_T.size() == std::size_t(c.fp_chunks()) * c.action_len * 4);  // x_init [9, 16, 4]
  PlanOptions o;
  o.noise = &good;
  const Plan before = p.plan(s, o);
  auto with = [&](std::size_t i, float v) {
    NoiseTape t = good;
    t.x_T[i] = v;
    PlanOptions ot = o;
    ot.noise = &t;
    return plan_error(p, s, ot);
  };
  CHECK(with(3, NAN) == "noise tape: 'x_T' (Flow Planner's x_init) value nan at flat index 3 is not finite");
  CHECK(with(575, -INFINITY) == "noise tape: 'x_T' (Flow Planner's x_init) value -inf at flat index 575 is not finite");
  CHECK(with(0, 2e3f) == "noise tape: 'x_T' (Flow Planner's x_init) value 2000 at flat index 0: expected |value| <= 1000");
  CHECK(with(0, 9.5f) == "no error");
  NoiseTape shorter = good;
  shorter.x_T.pop_back();
  PlanOptions os = o;
  os.noise = &shorter;
  CHECK(plan_error(p, s, os) == "noise tape: 'x_T' (Flow Planner's x_init) has 575 values, expected 576");
  CHECK(same_bits(p.plan(s, o), before));
  // dfp-plan's check of the tape it read: x_T alone, whatever the steps.
  CHECK_NOTHROW(check_noise_tape(c, c.sampler.steps, good));
  CHECK_NOTHROW(check_noise_tape(c, 1, good));
  CHECK_THROWS_WITH_AS(check_noise_tape(c, 4, shorter),
                       "noise tape: 'x_T' (Flow Planner's x_init) has 575 values, expected 576", Error);
}

TEST_CASE("Flow Planner: steps, cfg_weight and the temperature outside their ranges are refused like DFP's") {
  FpCase k;
  Planner& p = k.planner;
  const Scene& s = k.scene;
  PlanOptions good;
  good.seed = 5;
  const Plan before = p.plan(s, good);
  const std::string max = std::to_string(p.max_steps());
  struct Case {
    std::optional<int> steps;
    std::optional<float> w, temperature;
    std::string error;
  } cases[] = {
      {0, {}, {}, "plan: steps = 0: expected 1 .. " + max + " (PlannerOptions::max_steps)"},
      {p.max_steps() + 1, {}, {}, "plan: steps = " + std::to_string(p.max_steps() + 1) + ": expected 1 .. " + max +
                                      " (PlannerOptions::max_steps)"},
      {{}, NAN, {}, "plan: cfg_weight = nan: expected -10 .. 10"},
      {{}, 1e30f, {}, "plan: cfg_weight = " + g9(1e30f) + ": expected -10 .. 10"},
      {{}, {}, INFINITY, "plan: init_noise_std = inf: expected 0 .. 10"},
      {{}, {}, -1.0f, "plan: init_noise_std = -1: expected 0 .. 10"},
  };
  for (const Case& e : cases) {
    PlanOptions o = good;
    o.steps = e.steps, o.cfg_weight = e.w, o.init_noise_std = e.temperature;
    CHECK(plan_error(p, s, o) == e.error);
  }
  // Flow Planner has no history annealing: beta is not its parameter, and ignored.
  PlanOptions o = good;
  o.history_anneal_beta = -1e30f;
  CHECK(plan_error(p, s, o) == "no error");
  CHECK(same_bits(p.plan(s, good), before));
}

namespace {

// A golden case's sizes and statistics with every weight at the loader's
// limit (kMaxAbsWeight): every check of the model file and of the scene
// passes, and the network's activations leave fp32's range.
std::shared_ptr<const Model> saturated_model(const Config& c) {
  Weights w = random_weights(c, 3);
  for (auto& [name, t] : w) std::fill(t.data.begin(), t.data.end(), kMaxAbsWeight);
  const auto bytes = build_model_file(c, w, "test");
  return Model::from_bytes(bytes.data(), bytes.size(), "saturated.dfp");
}

}  // namespace

TEST_CASE("a plan whose network output is not finite is refused, naming the point") {
  for (const char* name : {"dfp_small", "dp_small", "fp_small"}) {
    CAPTURE(name);
    const bool fp = std::string(name) == "fp_small";
    const Config c = fp ? test::fp_config() : read_args_json(test::data(std::string(name) + "/args.json"));
    Planner p(saturated_model(c), one_thread());
    const Scene s = Scene::from_npz(test::data(std::string(name) + "/scene_0.npz"), c);
    PlanOptions o;
    o.seed = 5;
    const std::string e = plan_error(p, s, o);
    CHECK(e.rfind("plan: the network's output is not finite (ego point 0: x = ", 0) == 0);
    CHECK(e.find("): no plan") == e.size() - 10);
    // Refused again the same way: the failed plan left nothing behind.
    CHECK(plan_error(p, s, o) == e);
  }
}

TEST_CASE("an in-place plan that throws leaves the caller's Plan as it was") {
  for (const char* name : {"dfp_small", "dp_small", "fp_small"}) {
    CAPTURE(name);
    const bool fp = std::string(name) == "fp_small";
    const Config c = fp ? test::fp_config() : read_args_json(test::data(std::string(name) + "/args.json"));
    const Scene s = Scene::from_npz(test::data(std::string(name) + "/scene_0.npz"), c);
    const auto bytes = build_model_file(c, random_weights(c, 3), "test");
    Planner good(Model::from_bytes(bytes.data(), bytes.size(), "random.dfp"), one_thread());
    Planner bad(saturated_model(c), one_thread());
    PlanOptions o;
    o.seed = 5;
    Plan out;
    good.plan(s, o, out);
    const Plan before = out;
    REQUIRE(std::all_of(before.ego_norm.begin(), before.ego_norm.end(), [](float v) { return std::isfinite(v); }));
    CHECK(before.neighbors.size() == (c.arch == Arch::dp ? std::size_t(c.predicted_neighbor_num) : 0u));
    CHECK_THROWS_WITH_AS(bad.plan(s, o, out), doctest::Contains("the network's output is not finite"), Error);
    // Every point of the caller's plan, ego and neighbours, bit for bit.
    CHECK(same_bits(out, before));
    auto same_points = [](const std::vector<TrajectoryPoint>& a, const std::vector<TrajectoryPoint>& b) {
      return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(TrajectoryPoint)) == 0;
    };
    CHECK(same_points(out.ego, before.ego));
    REQUIRE(out.neighbors.size() == before.neighbors.size());
    for (std::size_t i = 0; i < out.neighbors.size(); ++i) CHECK(same_points(out.neighbors[i], before.neighbors[i]));
  }
}

TEST_CASE("check_plan_output names the agent, the point and the values") {
  Plan plan;
  plan.ego.assign(4, TrajectoryPoint{0.1f, 1.0f, 2.0f, 1.0f, 0.0f, 0.0f});
  CHECK_NOTHROW(check_plan_output(plan));
  plan.neighbors.assign(2, plan.ego);
  CHECK_NOTHROW(check_plan_output(plan));
  plan.neighbors[1][3].sin_h = INFINITY;
  CHECK_THROWS_WITH(check_plan_output(plan),
                    "plan: the network's output is not finite (neighbour 2 point 3: x = 1, y = 2, cos = 1, sin = inf): "
                    "no plan");
  plan.ego[2].x = std::nanf("");
  CHECK_THROWS_WITH(check_plan_output(plan),
                    "plan: the network's output is not finite (ego point 2: x = nan, y = 2, cos = 1, sin = 0): no plan");
}
