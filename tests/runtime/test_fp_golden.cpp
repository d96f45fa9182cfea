// The Flow Planner planner against the golden case fp_small (an independent
// float64 implementation of FLOW_PLANNER.md, itself checked against the
// official code on the same weights; ../shared/golden/fp_small, copied to
// tests/data). Tolerance (FLOW_PLANNER.md 6): every output within 1e-4 in
// normalised units (2e-3 m); the reference's own fp32 run is within 7e-6.
// Intermediates (encoder tokens, distances, every ODE evaluation's x1 and
// velocities) are held to the same 1e-4.
#include <doctest/doctest.h>

#include <cstdlib>
#include <cstring>

#include "kernels/kernels.h"
#include "tests/common/determinism.h"
#include "tests/common/fp_case.h"
#include "tests/common/gen_paths.h"

using namespace dfp;

namespace {

constexpr double kTolNorm = 1e-4;
constexpr double kTolMetres = 2e-3;

using test::fp_config;
using test::fp_model;

NoiseTape fp_tape() { return test::noise_tape("fp_small"); }

Scene fp_scene(const Config& c, int i) { return Scene::from_npz(test::data("fp_small/scene_" + std::to_string(i) + ".npz"), c); }

std::vector<float> denormalised(const Plan& p) {
  std::vector<float> v;
  for (const auto& q : p.ego) v.insert(v.end(), {q.x, q.y, q.cos_h, q.sin_h});
  return v;
}

std::vector<float> flat(const std::vector<std::vector<float>>& v) {
  std::vector<float> out;
  for (const auto& r : v) out.insert(out.end(), r.begin(), r.end());
  return out;
}

template <class T>
std::vector<double> invalid_of(const T& valid) {
  std::vector<double> out;
  for (double v : valid) out.push_back(v != 0 ? 0.0 : 1.0);
  return out;
}

void check_plan(const Plan& plan, const test::Golden& g, const std::string& s, const std::string& traj) {
  const double dn = test::max_abs_diff(plan.ego_norm, g.get(s + traj + "_norm"));
  const double dm = test::max_abs_diff(denormalised(plan), g.get(s + traj));
  MESSAGE(s << traj << " max |diff| normalised " << dn << ", " << dm << " m");
  CHECK(dn < kTolNorm);
  CHECK(dm < kTolMetres);
}

}  // namespace

TEST_CASE("fp_small: every scene matches the golden encoder, distances, ODE evaluations and trajectories") {
  const Config c = fp_config();
  auto model = fp_model(c);
  Planner planner(model);
  CHECK(test::is_kernel_path_of(planner.kernel_path(), kernels::active_isa()));  // the best path's set
  test::Golden g("fp_small");
  const NoiseTape tape = fp_tape();
  for (int i = 0; i < 4; ++i) {
    const std::string s = "scene_" + std::to_string(i) + "/";
    CAPTURE(s);
    Scene scene = fp_scene(c, i);
    Trace tr;
    PlanOptions o;
    o.noise = &tape;
    o.trace = &tr;
    Plan plan = planner.plan(scene, o);
    // Encoder: H0 = [agents; static], H1 = lanes; r; the distances of both branches.
    std::vector<double> ctx = g.get(s + "tok_A"), lanes = g.get(s + "tok_B");
    ctx.insert(ctx.end(), lanes.begin(), lanes.end());
    CHECK(test::max_abs_diff(tr.C, ctx) < kTolNorm);
    std::vector<double> valid = g.get(s + "valid_A"), vb = g.get(s + "valid_B");
    valid.insert(valid.end(), vb.begin(), vb.end());
    CHECK(test::max_abs_diff(tr.token_invalid, invalid_of(valid)) == 0);
    CHECK(test::max_abs_diff(tr.r, g.get(s + "r")) < kTolNorm);
    CHECK(test::max_abs_diff(tr.dist, g.get(s + "dist")) < kTolNorm);
    CHECK(test::max_abs_diff(tr.dist_uncond, g.get(s + "dist_u")) < kTolNorm);
    std::vector<double> ctx_u = g.get(s + "tok_A_u");
    ctx_u.insert(ctx_u.end(), lanes.begin(), lanes.end());
    CHECK(test::max_abs_diff(tr.C_uncond, ctx_u) < kTolNorm);
    std::vector<double> valid_u = g.get(s + "valid_A_u");
    valid_u.insert(valid_u.end(), vb.begin(), vb.end());
    CHECK(test::max_abs_diff(tr.token_invalid_uncond, invalid_of(valid_u)) == 0);
    // The ODE: its float32 grid, every evaluation's state, x1 and velocities.
    CHECK(test::max_abs_diff(tr.eval_t, g.get(s + "evals_t")) == 0);
    REQUIRE(tr.state.size() == 8);
    REQUIRE(tr.g_out.size() == 8);
    REQUIRE(tr.u_out.size() == 8);
    CHECK(test::max_abs_diff(flat(tr.state), g.get(s + "evals_x")) < kTolNorm);
    CHECK(test::max_abs_diff(flat(tr.g_out), g.get(s + "evals_c_x1")) < kTolNorm);
    CHECK(test::max_abs_diff(flat(tr.u_out), g.get(s + "evals_u_x1")) < kTolNorm);
    CHECK(test::max_abs_diff(flat(tr.g_v), g.get(s + "evals_c_v")) < kTolNorm);
    CHECK(test::max_abs_diff(flat(tr.u_v), g.get(s + "evals_u_v")) < kTolNorm);
    CHECK(test::max_abs_diff(flat(tr.x0_fused), g.get(s + "evals_v")) < kTolNorm);
    CHECK(test::max_abs_diff(tr.chunks, g.get(s + "chunks_norm")) < kTolNorm);
    check_plan(plan, g, s, "traj");
    std::vector<float> heading;
    for (const auto& q : plan.ego) heading.push_back(q.heading);
    CHECK(test::max_abs_diff(heading, g.get(s + "heading")) < 1e-3);
    // Without CFG (w = 1): only the conditional branch runs.
    PlanOptions nc;
    nc.noise = &tape;
    nc.cfg_weight = 1.0f;
    Trace tn;
    nc.trace = &tn;
    Plan pn = planner.plan(scene, nc);
    CHECK(tn.u_out.empty());
    CHECK(tn.g_out.size() == 8);
    check_plan(pn, g, s, "traj_nocfg");
  }
}

TEST_CASE("fp_small: Euler on the same steps matches the golden trajectories") {
  const Config c = fp_config(OdeMethod::euler);
  Planner planner(fp_model(c));
  test::Golden g("fp_small");
  const NoiseTape tape = fp_tape();
  for (int i = 0; i < 4; ++i) {
    const std::string s = "scene_" + std::to_string(i) + "/";
    CAPTURE(s);
    PlanOptions o;
    o.noise = &tape;
    Trace tr;
    o.trace = &tr;
    check_plan(planner.plan(fp_scene(c, i), o), g, s, "traj_euler");
    CHECK(tr.state.size() == 4);
  }
}

TEST_CASE("fp_small: every ISA path this CPU has plans within tolerance") {
  const Config c = fp_config();
  auto model = fp_model(c);
  test::Golden g("fp_small");
  const NoiseTape tape = fp_tape();
  Scene scene = fp_scene(c, 1);
  const kernels::Isa before = kernels::active_isa();
  for (int i = 0; i < kernels::kIsaCount; ++i) {
    const auto isa = kernels::Isa(i);
    if (!kernels::isa_supported(isa)) continue;
    CAPTURE(std::string(kernels::isa_name(isa)));
    kernels::force_isa(isa);
    // Built after the path is forced: a planner takes its kernel set (the
    // path's generated set, else the generic one) at construction.
    Planner planner(model);
    CAPTURE(std::string(planner.kernel_path()));
    CHECK(std::string(planner.isa()) == kernels::isa_name(isa));
    CHECK(test::is_kernel_path_of(planner.kernel_path(), isa));
    std::uint64_t calls[kernels::kIsaCount];
    for (int j = 0; j < kernels::kIsaCount; ++j) calls[j] = kernels::isa_calls(kernels::Isa(j));
    PlanOptions o;
    o.noise = &tape;
    check_plan(planner.plan(scene, o), g, "scene_1/", "traj");
    CHECK(kernels::isa_calls(isa) > calls[i]);  // kernels of the path under test ran, on no other path
    for (int j = 0; j < kernels::kIsaCount; ++j)
      if (j != i) CHECK_MESSAGE(kernels::isa_calls(kernels::Isa(j)) == calls[j], "a kernel ran on " << kernels::isa_name(kernels::Isa(j)));
  }
  kernels::force_isa(before);
}

TEST_CASE("fp_small: the raw-observation switch runs the encoder on the values as given") {
  // A raw-mode model (a checkpoint before upstream 5e8a46e) plans what a
  // normalising model with identity statistics plans, bit for bit, and not
  // what the normalising model with the real statistics plans.
  const Config raw = fp_config(OdeMethod::midpoint, false);
  Config identity = fp_config();
  for (auto& [key, n] : identity.observation_normalizer) {
    std::fill(n.mean.begin(), n.mean.end(), 0.0f);
    std::fill(n.std.begin(), n.std.end(), 1.0f);
  }
  Planner p_raw(fp_model(raw)), p_id(fp_model(identity)), p_norm(fp_model(fp_config()));
  const NoiseTape tape = fp_tape();
  const Scene scene = fp_scene(raw, 2);
  PlanOptions o;
  o.noise = &tape;
  const Plan a = p_raw.plan(scene, o), b = p_id.plan(scene, o), n = p_norm.plan(scene, o);
  REQUIRE(a.ego_norm.size() == b.ego_norm.size());
  CHECK(std::memcmp(a.ego_norm.data(), b.ego_norm.data(), a.ego_norm.size() * sizeof(float)) == 0);
  CHECK(test::max_abs_diff(a.ego_norm, std::vector<double>(n.ego_norm.begin(), n.ego_norm.end())) > 1e-2);
}

TEST_CASE("fp_small: one seed gives the same bits on 1 and 2 threads (the second thread ran), both kernel sets, cached as recomputed") {
  const Config c = fp_config();
  auto model = fp_model(c);
  Scene scene = fp_scene(c, 0);
  PlanOptions o;
  o.seed = 1234;
  PlannerOptions p1;
  p1.threads = 1;
  p1.pin = false;
  PlannerOptions p2 = p1;
  p2.threads = 2;
  PlannerOptions pr = p2;
  pr.recompute = true;
  Planner one(model, p1), two(model, p2), re(model, pr);
  const Plan a = one.plan(scene, o);
  REQUIRE(a.ego_norm.size() == 320);
  // Every point of 2-thread plans the second member ran slices of, on the
  // automatic set (generated where the build has one) and on the generic set.
  test::check_two_threads(two, scene, o, a);
  PlannerOptions g1 = p1, g2 = p2;
  g1.kernels = g2.kernels = KernelPath::generic;
  Planner one_generic(model, g1), two_generic(model, g2);
  CHECK(std::string(two_generic.kernel_path()) == "generic");
  const Plan ag = one_generic.plan(scene, o);
  CHECK(test::same_bits(a, ag));
  test::check_two_threads(two_generic, scene, o, ag);
  CHECK(test::same_bits(a, re.plan(scene, o)));
  // Another seed, another plan; the same seed twice, the same plan.
  PlanOptions o2 = o;
  o2.seed = 99;
  CHECK(test::max_abs_diff(one.plan(scene, o2).ego_norm, std::vector<double>(a.ego_norm.begin(), a.ego_norm.end())) > 1e-3);
  CHECK(test::same_bits(a, one.plan(scene, o)));
}

TEST_CASE("fp_small: every 2-thread schedule of an evaluation (DFP_FP_SCHEDULE) gives the 1-thread bits, both kernel sets") {
  const Config c = fp_config();
  auto model = fp_model(c);
  Scene scene = fp_scene(c, 0);
  PlanOptions o;
  o.seed = 1234;
  for (KernelPath k : {KernelPath::automatic, KernelPath::generic}) {
    PlannerOptions p1;
    p1.threads = 1;
    p1.pin = false;
    p1.kernels = k;
    Planner one(model, p1);
    const Plan want = one.plan(scene, o);
    for (const char* s : {"columns", "tail", "branch"}) {
      CAPTURE(s);
      REQUIRE(setenv("DFP_FP_SCHEDULE", s, 1) == 0);
      PlannerOptions p2 = p1;
      p2.threads = 2;
      Planner two(model, p2);
      unsetenv("DFP_FP_SCHEDULE");
      test::check_two_threads(two, scene, o, want);
    }
  }
  REQUIRE(setenv("DFP_FP_SCHEDULE", "rows", 1) == 0);
  PlannerOptions p;
  p.pin = false;
  CHECK_THROWS_WITH_AS(Planner(model, p), "planner: DFP_FP_SCHEDULE 'rows': expected columns, tail or branch",
                       dfp::Error);
  unsetenv("DFP_FP_SCHEDULE");
}
