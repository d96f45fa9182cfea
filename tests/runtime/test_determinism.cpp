// The same seed gives the same bits on every run, and 1 and 2 threads give
// the same bits: work is split by output columns, heads or rows, never
// inside a reduction.
#include <doctest/doctest.h>

#include <cstring>
#include <string>

#include "kernels/isa.h"
#include "runtime/generated.h"
#include "tests/common/cases.h"

using namespace dfp;

namespace {

bool same_bits(const Plan& a, const Plan& b) {
  return a.ego_norm.size() == b.ego_norm.size() &&
         std::memcmp(a.ego_norm.data(), b.ego_norm.data(), a.ego_norm.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("seeded plans are bit-reproducible across runs and thread counts") {
  for (const char* name : {"dfp_small", "dp_small"}) {
    CAPTURE(name);
    auto model = test::load_case(name);
    Scene scene = Scene::from_npz(test::data(std::string(name) + "/scene_1.npz"), model->config());
    PlannerOptions one, two;
    one.threads = 1;
    two.threads = 2;
    Planner p1(model, one), p2(model, two);
    PlanOptions o;
    o.seed = 42;
    Plan a = p2.plan(scene, o);
    Plan b = p2.plan(scene, o);
    Plan c = p1.plan(scene, o);
    CHECK(same_bits(a, b));
    CHECK(same_bits(a, c));
    o.seed = 43;
    Plan d = p2.plan(scene, o);
    CHECK_FALSE(same_bits(a, d));
    // The worst case (every slot valid) too: the largest GEMMs split most.
    Scene worst = Scene::worst_case(model->config());
    CHECK(same_bits(p1.plan(worst, o), p2.plan(worst, o)));
    // With both CFG branches, 2 threads on the generated kernels give each
    // member a whole branch; the generic path splits every op by columns
    // or heads instead: all three agree.
    PlannerOptions generic = two;
    generic.kernels = KernelPath::generic;
    Planner pg(model, generic);
    o.cfg_weight = 0.2f;
    const Plan g2 = pg.plan(scene, o), b1 = p1.plan(scene, o), b2 = p2.plan(scene, o);
    CHECK(same_bits(g2, b1));
    CHECK(same_bits(g2, b2));
    // The 2-thread planner really ran on 2 threads: member 1 took slices.
    CHECK(p2.slices_run(1) > 0);
    // dfp_small's generated set ran where this build has one for the active
    // path (the sanitizer presets generate AVX2 sets only: DFP_KERNEL_GEN_PATHS).
    if (std::string(name) == "dfp_small" &&
        gen::find(model->config().signature(), kernels::isa_name(kernels::active_isa())))
      CHECK(std::string(p2.kernel_path()) != "generic");
  }
}

TEST_CASE("bad scenes get an error naming the key, and the planner stays usable") {
  auto model = test::load_case("dfp_small");
  Planner p(model);
  Scene good = Scene::from_npz(test::data("dfp_small/scene_0.npz"), model->config());
  Scene bad = good;
  std::vector<float> lanes = good.find("lanes")->data;
  lanes[12 * 3 + 1] = std::nanf("");
  bad.set("lanes", lanes, {40, 20, 12});
  CHECK_THROWS_WITH_AS(p.plan(bad), "scene: key 'lanes' value nan at flat index 37 is not finite", Error);
  Scene wrong = good;
  wrong.set("static_objects", std::vector<float>(40, 0.0f), {4, 10});
  CHECK_THROWS_WITH_AS(p.plan(wrong), "scene: key 'static_objects' has shape [4, 10], expected [5, 10]", Error);
  Scene missing;
  CHECK_THROWS_WITH_AS(p.plan(missing), "scene: missing key 'ego_current_state' (expected shape [10])", Error);
  PlanOptions o;
  o.seed = 3;
  Plan a = p.plan(good, o);
  CHECK(a.ego.size() == 80);
  CHECK(std::isfinite(a.ego.back().x));
}

TEST_CASE("a noise tape of the wrong size is an error") {
  auto model = test::load_case("dfp_small");
  Planner p(model);
  Scene s = Scene::from_npz(test::data("dfp_small/scene_0.npz"), model->config());
  NoiseTape t = test::noise_tape("dfp_small");
  t.eps_u.pop_back();
  PlanOptions o;
  o.noise = &t;
  CHECK_THROWS_WITH_AS(p.plan(s, o), "noise tape: 'eps_u' has 879 values, expected 880", Error);
}

TEST_CASE("scene npz errors name the key and the expected shape") {
  auto model = test::load_case("dp_small");
  // A DFP scene has every DP key; a DP model reads it. A DFP model needs ego_agent_past.
  CHECK_NOTHROW(Scene::from_npz(test::data("dfp_small/scene_0.npz"), model->config()));
  auto dfp = test::load_case("dfp_small");
  CHECK_THROWS_WITH_AS(Scene::from_npz(test::data("dp_small/scene_0.npz"), dfp->config()),
                       (test::data("dp_small/scene_0.npz") + ": missing key 'ego_agent_past' (expected shape [21, 4])").c_str(),
                       Error);
}

TEST_CASE("the cached path gives the same bits as recomputing everything per call") {
  for (const char* name : {"dfp_small", "dp_small"}) {
    CAPTURE(name);
    auto model = test::load_case(name);
    PlannerOptions rec;
    rec.recompute = true;
    Planner cached(model), recomputed(model, rec);
    for (int i = 0; i < 4; ++i) {
      Scene scene = Scene::from_npz(test::data(std::string(name) + "/scene_" + std::to_string(i) + ".npz"),
                                    model->config());
      for (float w : {0.2f, 0.0f, 1.0f}) {
        PlanOptions o;
        o.seed = 11 + std::uint64_t(i);
        o.cfg_weight = w;
        CHECK(same_bits(cached.plan(scene, o), recomputed.plan(scene, o)));
      }
    }
  }
}
