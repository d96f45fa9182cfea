// The whole planner against the golden cases of ../shared/golden (copied to
// tests/data): an independent float64 PyTorch implementation of the spec.
// Tolerance (MODEL.md): every output coordinate within 1e-4 of the reference
// in normalised units, 2e-3 m after de-normalisation. Intermediate tensors
// (C, r, the first denoiser outputs) are held to the same 1e-4: their fp32
// vs fp64 gap in case.json is below 4e-6.
#include <doctest/doctest.h>

#include "kernels/kernels.h"
#include "tests/common/cases.h"
#include "tests/common/gen_paths.h"

using namespace dfp;

namespace {

constexpr double kTolNorm = 1e-4;
constexpr double kTolMetres = 2e-3;

std::vector<float> denormalised(const Plan& p) {
  std::vector<float> v;
  for (const auto& q : p.ego) v.insert(v.end(), {q.x, q.y, q.cos_h, q.sin_h});
  return v;
}

void check_dfp_scene(Planner& planner, const test::Golden& g, int i, bool full) {
  const std::string s = "scene_" + std::to_string(i) + "/";
  CAPTURE(s);
  const Config& c = planner.model().config();
  Scene scene = Scene::from_npz(test::data("dfp_small/scene_" + std::to_string(i) + ".npz"), c);
  NoiseTape tape = test::noise_tape("dfp_small");
  Trace tr;
  PlanOptions o;
  o.noise = &tape;
  o.trace = &tr;
  Plan plan = planner.plan(scene, o);
  if (full) {
    CHECK(test::max_abs_diff(tr.C, g.get(s + "C")) < kTolNorm);
    CHECK(test::max_abs_diff(tr.r, g.get(s + "r")) < kTolNorm);
    CHECK(test::max_abs_diff(tr.token_invalid, g.get(s + "token_invalid")) == 0);
    CHECK(test::max_abs_diff(tr.eval_t, g.get(s + "eval_t")) < 1e-12);
    REQUIRE(tr.u_X.size() == 11);
    REQUIRE(tr.g_X.size() == 11);
    CHECK(test::max_abs_diff(tr.u_X[0], g.get(s + "first_u_X")) < 1e-5);
    CHECK(test::max_abs_diff(tr.g_X[0], g.get(s + "first_g_X")) < 1e-5);
    CHECK(test::max_abs_diff(tr.u_t[0], g.get(s + "first_u_t")) < 1e-6);
    CHECK(test::max_abs_diff(tr.g_t[0], g.get(s + "first_g_t")) < 1e-6);
    CHECK(test::max_abs_diff(tr.u_out[0], g.get(s + "first_u_out")) < kTolNorm);
    CHECK(test::max_abs_diff(tr.g_out[0], g.get(s + "first_g_out")) < kTolNorm);
  }
  const double dn = test::max_abs_diff(plan.ego_norm, g.get(s + "traj_norm"));
  const double dm = test::max_abs_diff(denormalised(plan), g.get(s + "traj"));
  MESSAGE(s << " traj_norm max |diff| " << dn << ", traj " << dm << " m");
  CHECK(dn < kTolNorm);
  CHECK(dm < kTolMetres);
  std::vector<float> heading;
  for (const auto& q : plan.ego) heading.push_back(q.heading);
  CHECK(test::max_abs_diff(heading, g.get(s + "heading")) < 1e-3);
  if (!full) return;
  for (float w : {0.0f, 1.0f}) {
    const std::string k = w == 0.0f ? "traj_w0" : "traj_w1";
    PlanOptions ow;
    ow.noise = &tape;
    ow.cfg_weight = w;
    Trace tw;
    ow.trace = &tw;
    Plan pw = planner.plan(scene, ow);
    // A branch whose weight is zero is not run.
    CHECK(tw.u_X.size() == (w == 1.0f ? 0u : 11u));
    CHECK(tw.g_X.size() == (w == 0.0f ? 0u : 11u));
    CHECK(test::max_abs_diff(pw.ego_norm, g.get(s + k + "_norm")) < kTolNorm);
    CHECK(test::max_abs_diff(denormalised(pw), g.get(s + k)) < kTolMetres);
  }
}

void check_dp_scene(Planner& planner, const test::Golden& g, int i) {
  const Config& c = planner.model().config();
  const NoiseTape tape = test::noise_tape("dp_small");
  const std::string s = "scene_" + std::to_string(i) + "/";
  CAPTURE(s);
  Scene scene = Scene::from_npz(test::data("dp_small/scene_" + std::to_string(i) + ".npz"), c);
  Trace tr;
  PlanOptions o;
  o.noise = &tape;
  o.trace = &tr;
  Plan plan = planner.plan(scene, o);
  CHECK(test::max_abs_diff(tr.C, g.get(s + "C")) < kTolNorm);
  CHECK(test::max_abs_diff(tr.r, g.get(s + "r")) < kTolNorm);
  CHECK(test::max_abs_diff(tr.token_invalid, g.get(s + "token_invalid")) == 0);
  REQUIRE(tr.u_X.size() == 11);
  CHECK(test::max_abs_diff(tr.u_X[0], g.get(s + "first_X")) < 1e-5);
  CHECK(test::max_abs_diff(tr.u_out[0], g.get(s + "first_out")) < kTolNorm);
  // prediction [P, F, 4], de-normalised per agent.
  std::vector<float> pred;
  for (const auto& q : plan.ego) pred.insert(pred.end(), {q.x, q.y, q.cos_h, q.sin_h});
  for (const auto& n : plan.neighbors)
    for (const auto& q : n) pred.insert(pred.end(), {q.x, q.y, q.cos_h, q.sin_h});
  const double dm = test::max_abs_diff(pred, g.get(s + "prediction"));
  auto pn = g.get(s + "prediction_norm");
  pn.resize(std::size_t(c.future_len) * 4);  // the ego's rows
  const double dn = test::max_abs_diff(plan.ego_norm, pn);
  MESSAGE(s << " prediction max |diff| " << dm << " m, ego normalised " << dn);
  CHECK(dm < kTolMetres);
  CHECK(dn < kTolNorm);
}

// Runs f(planner) on every ISA path this CPU has, on a planner built after
// the path was forced: a planner takes its kernel set at construction (the
// generated set of its model and the active path, else the generic set), so
// one built before would run another path's blocks. Checks that the planner
// runs the forced path with that path's set (tests/common/gen_paths.h), that
// kernels of the path ran and that no dispatched kernel ran on another path
// (on the generic set, scalar included, every kernel of the plan is dispatched).
template <class F>
void on_every_isa(const std::shared_ptr<const Model>& model, F&& f) {
  const kernels::Isa before = kernels::active_isa();
  for (int k = 0; k < kernels::kIsaCount; ++k) {
    const auto isa = kernels::Isa(k);
    if (!kernels::isa_supported(isa)) continue;
    const std::string isa_str = kernels::isa_name(isa);
    CAPTURE(isa_str);
    kernels::force_isa(isa);
    Planner planner(model);
    const std::string kernel_path = planner.kernel_path();
    CAPTURE(kernel_path);
    CHECK(std::string(planner.isa()) == isa_str);
    CHECK(test::is_kernel_path_of(kernel_path, isa));
    std::uint64_t calls[kernels::kIsaCount];
    for (int j = 0; j < kernels::kIsaCount; ++j) calls[j] = kernels::isa_calls(kernels::Isa(j));
    f(planner);
    CHECK(kernels::isa_calls(isa) > calls[k]);  // kernels of the path under test ran
    for (int j = 0; j < kernels::kIsaCount; ++j)
      if (j != k) CHECK_MESSAGE(kernels::isa_calls(kernels::Isa(j)) == calls[j], "a kernel ran on " << kernels::isa_name(kernels::Isa(j)));
  }
  kernels::force_isa(before);
}

}  // namespace

TEST_CASE("dfp_small: every scene matches the golden tensors and trajectories") {
  auto model = test::load_case("dfp_small");
  Planner planner(model);
  CHECK(test::is_kernel_path_of(planner.kernel_path(), kernels::active_isa()));  // the best path's set
  test::Golden g("dfp_small");
  for (int i = 0; i < 4; ++i) check_dfp_scene(planner, g, i, true);
}

// Scene 0 on every path apart from the others: the emulated aarch64 run
// (tests/runtime/CMakeLists.txt) takes it alone, a whole scalar plan
// within the budget of qemu.
TEST_CASE("dfp_small: scene 0 on every ISA path this CPU has plans within tolerance") {
  auto model = test::load_case("dfp_small");
  test::Golden g("dfp_small");
  on_every_isa(model, [&](Planner& planner) { check_dfp_scene(planner, g, 0, false); });
}

TEST_CASE("dfp_small: scenes 1-3 on every ISA path this CPU has plan within tolerance") {
  auto model = test::load_case("dfp_small");
  test::Golden g("dfp_small");
  on_every_isa(model, [&](Planner& planner) {
    for (int i = 1; i < 4; ++i) check_dfp_scene(planner, g, i, false);
  });
}

TEST_CASE("dp_small: every scene matches the golden tensors and predictions") {
  auto model = test::load_case("dp_small");
  Planner planner(model);
  CHECK(test::is_kernel_path_of(planner.kernel_path(), kernels::active_isa()));  // the best path's set
  test::Golden g("dp_small");
  for (int i = 0; i < 4; ++i) check_dp_scene(planner, g, i);
}

TEST_CASE("dp_small: scene 0 on every ISA path this CPU has plans within tolerance") {
  auto model = test::load_case("dp_small");
  test::Golden g("dp_small");
  on_every_isa(model, [&](Planner& planner) { check_dp_scene(planner, g, 0); });
}

TEST_CASE("dp_small: scenes 1-3 on every ISA path this CPU has plan within tolerance") {
  auto model = test::load_case("dp_small");
  test::Golden g("dp_small");
  on_every_isa(model, [&](Planner& planner) {
    for (int i = 1; i < 4; ++i) check_dp_scene(planner, g, i);
  });
}
