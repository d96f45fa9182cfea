// The same seed gives the same bits on every run, and 1 and 2 threads give
// the same bits: work is split by output columns, heads or rows, never
// inside a reduction.
#include <doctest/doctest.h>

#include <cstring>
#include <string>

#include "kernels/kernels.h"
#include "tests/common/cases.h"
#include "tests/common/determinism.h"
#include "tests/common/gen_paths.h"

using namespace dfp;

using test::check_two_threads;
using test::same_bits;

TEST_CASE("seeded plans are bit-reproducible across runs and thread counts") {
  for (const char* name : {"dfp_small", "dp_small"}) {
    CAPTURE(name);
    auto model = test::load_case(name);
    const Config& c = model->config();
    Scene scene = Scene::from_npz(test::data(std::string(name) + "/scene_1.npz"), c);
    // The worst case (every slot valid) too: the largest GEMMs split most.
    Scene worst = Scene::worst_case(c);
    // With both CFG branches (w = 0.2), 2 threads on DFP's generated kernels
    // give each member a whole branch; the generic set splits every op by
    // columns or heads instead. Each set's 2-thread plans against its
    // 1-thread plans, and the two sets against each other.
    Plan cfg_on[2];
    const KernelPath paths[2] = {KernelPath::automatic, KernelPath::generic};
    for (int k = 0; k < 2; ++k) {
      PlannerOptions one, two;
      one.threads = 1;
      two.threads = 2;
      one.kernels = two.kernels = paths[k];
      Planner p1(model, one), p2(model, two);
      const std::string kernel_path = p2.kernel_path();
      CAPTURE(kernel_path);
      CHECK(std::string(p1.kernel_path()) == kernel_path);
      // automatic: the generated set of the active path where this build has
      // one (the sanitizer presets generate AVX2 sets only), else the generic.
      if (paths[k] == KernelPath::automatic) CHECK(test::is_kernel_path_of(kernel_path, kernels::active_isa()));
      else CHECK(kernel_path == "generic");
      PlanOptions o;
      o.seed = 42;
      const Plan a = p1.plan(scene, o);
      // DP predicts its neighbours too: they are compared with the ego.
      CHECK(a.neighbors.size() == std::size_t(c.arch == Arch::dp ? c.predicted_neighbor_num : 0));
      check_two_threads(p2, scene, o, a);
      if (k == 0) {  // once: the same seed again, the same bits; another seed, another plan
        CHECK(same_bits(a, p1.plan(scene, o)));
        PlanOptions other = o;
        other.seed = 43;
        CHECK_FALSE(same_bits(a, p1.plan(scene, other)));
      }
      o.seed = 43;
      check_two_threads(p2, worst, o, p1.plan(worst, o));
      o.cfg_weight = 0.2f;
      cfg_on[k] = p1.plan(scene, o);
      check_two_threads(p2, scene, o, cfg_on[k]);
    }
    CHECK(same_bits(cfg_on[0], cfg_on[1]));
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
