// The kernels' ISA path is resolved when a Planner is built, on the
// constructing thread: DFP_ISA naming no usable path is the constructor's
// dfp::Error, never an exception inside a team job. Its own process: the
// path is chosen once per process, at the first Planner (or kernel call).
#include <doctest/doctest.h>

#include <cstdlib>
#include <string>

#include "kernels/kernels.h"
#include "tests/common/cases.h"

using namespace dfp;

TEST_CASE("DFP_ISA=bogus is a dfp::Error from the Planner constructor; fixed, the next planner plans") {
  REQUIRE(setenv("DFP_ISA", "bogus", 1) == 0);
  auto model = test::load_case("dfp_small");  // loading runs no kernel
  const Scene scene = Scene::from_npz(test::data("dfp_small/scene_0.npz"), model->config());
  std::string error = "no error";
  try {
    Planner p(model);  // 2 threads
  } catch (const Error& e) {
    error = e.what();
  }
  const std::string want = "Planner: DFP_ISA=\"bogus\" names no ISA path (known: ";
  CHECK(error.substr(0, want.size()) == want);
  CHECK(error.find("supported here: ") != std::string::npos);
  // Unset: the best path.
  REQUIRE(unsetenv("DFP_ISA") == 0);
  Planner p(model);
  const Plan plan = p.plan(scene);
  CHECK(plan.ego.size() == 80);
  CHECK(std::string(p.isa()) == kernels::isa_name(kernels::best_isa()));
}
