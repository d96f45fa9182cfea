// plan_flops (runtime/core/flops.h), the work the benchmarks divide by a phase's
// time to report a fraction of the FMA peak, against the multiply-adds the
// kernels were asked for in that plan (kernels::kernel_macs: every gemm and
// attention call through dispatch, which is every one on the generic kernel
// set), for every architecture, on the worst-case scene (every slot valid)
// and on a golden scene with empty slots.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "kernels/kernels.h"
#include "runtime/core/flops.h"
#include "tests/common/fp_case.h"

using namespace dfp;

namespace {

struct Count {
  double counted = 0;  // 2 x the kernels' multiply-adds of one plan
  double model = 0;    // plan_flops(...).plan()
};

Count count_plan(const std::shared_ptr<const Model>& m, const Scene& s) {
  PlannerOptions po;
  po.threads = 1;
  po.kernels = KernelPath::generic;
  Planner p(m, po);
  PlanOptions o;
  o.seed = 3;
  Plan out;
  p.plan(s, o, out);  // a first plan: nothing of the next one is left to first use
  const std::uint64_t before = kernels::kernel_macs();
  p.plan(s, o, out);
  const std::uint64_t after = kernels::kernel_macs();
  return {2.0 * double(after - before), plan_flops(m->config(), s, o).plan()};
}

void check_case(const char* name, const std::shared_ptr<const Model>& m, const Scene& typical) {
  const Config& c = m->config();
  const Scene worst = Scene::worst_case(c);
  for (const Scene* s : {&worst, &typical}) {
    const Count k = count_plan(m, *s);
    const double rel = (k.model - k.counted) / k.counted;
    const std::string what = std::string(name) + (s == &worst ? " worst case" : " scene_0");
    MESSAGE(what << ": kernels " << k.counted / 1e6 << " MFLOP, plan_flops "
                 << k.model / 1e6 << " MFLOP (" << rel * 100 << " %)");
    REQUIRE(k.counted > 0);
    if (s != &worst) {  // the empty slots are not encoded, nor counted
      const double enc_worst = plan_flops(c, worst).encoder, enc = plan_flops(c, *s).encoder;
      MESSAGE(what << ": encoder " << enc / 1e6 << " MFLOP, worst case " << enc_worst / 1e6 << " MFLOP");
      CHECK(enc < enc_worst);
    }
    // Exact: the count is the same sum of products in another order.
    CHECK(std::abs(rel) < 1e-9);
  }
}

}  // namespace

TEST_CASE("plan_flops is the kernels' multiply-adds of a plan: DFP, DP, worst case and a partly empty scene") {
  for (const char* name : {"dfp_small", "dp_small"}) {
    const auto m = test::load_case(name);
    check_case(name, m, Scene::from_npz(test::data(std::string(name) + "/scene_0.npz"), m->config()));
  }
}

TEST_CASE("plan_flops is the kernels' multiply-adds of a plan: Flow Planner, worst case and a partly empty scene") {
  const Config c = test::fp_config();
  const auto m = test::fp_model(c);
  check_case("fp_small", m, Scene::from_npz(test::data("fp_small/scene_0.npz"), c));
}
