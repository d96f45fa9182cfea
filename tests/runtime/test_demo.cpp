// The demo model (examples/models/dfp_demo: a small DFP trained on synthetic
// lane-following scenes; a demo, not a driving model) against its reference:
// each of the four held-out scenes, planned with the noise tape and the
// model's default sampler (10 steps, w 0.2, beta 2, sigma_init 0.5), must give
// the ADE and FDE (metres, against the scene's ego_agent_future) that the
// float64 reference sampler gave (metrics.json) within 2e-3 m, the contract's
// tolerance in metres (MODEL.md), on every ISA path this CPU has, with the
// kernel set a planner built on that path chooses and with the generic set.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kernels/kernels.h"
#include "tests/common/cases.h"

using namespace dfp;

namespace {

constexpr double kTolMetres = 2e-3;

std::string demo(const std::string& rel) { return std::string(DFP_DEMO_DIR) + "/" + rel; }

// scene_<i>.npz and its name in metrics.json (the scene's map_name is
// "synthetic_<name>"; a unicode array, which the .npz reader skips). The
// mapping is checked against metrics.json's gt_end_m below.
const char* const kScenes[4] = {"gentle_curve", "left_curve_red_light", "sparse_right_curve", "stopped_no_route"};

struct Reference {
  double ade = 0, fde = 0, gt_end = 0;
};

struct Case {
  std::string name;
  Scene scene;
  std::vector<double> future;  // [F][3]: x, y (metres, ego frame), heading
  Reference ref;
};

std::vector<Case> load_cases(const Config& c) {
  std::ifstream f(demo("metrics.json"));
  REQUIRE_MESSAGE(f.good(), demo("metrics.json") << ": cannot open");
  const nlohmann::json m = nlohmann::json::parse(std::string(std::istreambuf_iterator<char>(f), {}));
  std::vector<Case> cases;
  for (int i = 0; i < 4; ++i) {
    const std::string file = demo("scene_" + std::to_string(i) + ".npz");
    CAPTURE(file);
    Case k;
    k.name = kScenes[i];
    REQUIRE_MESSAGE(m["scenes"].contains(k.name), "metrics.json: no scene '" << k.name << "'");
    const auto& r = m["scenes"][k.name];
    k.ref = {r.at("ade_m").get<double>(), r.at("fde_m").get<double>(), r.at("gt_end_m").get<double>()};
    k.scene = Scene::from_npz(file, c);
    const io::TensorMap t = io::read_npz(file);
    REQUIRE_MESSAGE(t.count("ego_agent_future"), file << ": no key 'ego_agent_future'");
    const io::RawTensor& fut = t.at("ego_agent_future");
    REQUIRE_MESSAGE((fut.shape == std::vector<std::int64_t>{c.future_len, 3}),
                    file << ": ego_agent_future has the wrong shape, expected [" << c.future_len << ", 3]");
    k.future = fut.to_f64();
    // The scene is the one metrics.json names, and x, y are columns 0, 1:
    // the future's last point lies gt_end_m from the ego.
    const std::size_t last = std::size_t(c.future_len - 1) * 3;
    const double end = std::hypot(k.future[last], k.future[last + 1]);
    CHECK_MESSAGE(std::fabs(end - k.ref.gt_end) < 1e-4,
                  file << ": the future ends " << end << " m from the ego, metrics.json's " << k.name
                       << " says gt_end_m = " << k.ref.gt_end);
    cases.push_back(std::move(k));
  }
  return cases;
}

// ADE (mean over the F points) and FDE (the last point) of the plan's x, y
// against the future's, in metres.
Reference displacement(const Plan& p, const std::vector<double>& future) {
  REQUIRE(future.size() == p.ego.size() * 3);
  Reference d;
  for (std::size_t k = 0; k < p.ego.size(); ++k) {
    const double e = std::hypot(double(p.ego[k].x) - future[3 * k], double(p.ego[k].y) - future[3 * k + 1]);
    d.ade += e;
    if (k + 1 == p.ego.size()) d.fde = e;
  }
  d.ade /= double(p.ego.size());
  return d;
}

}  // namespace

TEST_CASE("dfp_demo: every held-out scene planned with the tape gives the reference's ADE and FDE within "
          "2e-3 m on every ISA path") {
  auto bytes = test::export_dir(DFP_DEMO_DIR);
  auto model = Model::from_bytes(bytes.data(), bytes.size(), "dfp_demo");
  const Config& c = model->config();
  // The model's defaults are the sampler the reference used.
  REQUIRE(c.sampler.steps == 10);
  const NoiseTape tape = test::read_noise_tape(demo("noise.npz"));
  const std::vector<Case> cases = load_cases(c);
  const kernels::Isa before = kernels::active_isa();
  int runs = 0;
  for (int i = 0; i < kernels::kIsaCount; ++i) {
    const auto isa = kernels::Isa(i);
    if (!kernels::isa_supported(isa)) continue;
    const std::string isa_str = kernels::isa_name(isa);
    // Before the planner: its kernel set is chosen for the path active at
    // construction.
    kernels::force_isa(isa);
    for (const KernelPath set : {KernelPath::automatic, KernelPath::generic}) {
      PlannerOptions po;
      po.kernels = set;
      Planner planner(model, po);
      const std::string kernel_path = planner.kernel_path();
      if (set == KernelPath::automatic && kernel_path == "generic") continue;  // the generic run below
      CAPTURE(isa_str);
      CAPTURE(kernel_path);
      REQUIRE(std::string(planner.isa()) == isa_str);
      const auto calls = kernels::isa_calls(isa);
      for (const Case& k : cases) {
        CAPTURE(k.name);
        PlanOptions o;
        o.noise = &tape;
        const Plan plan = planner.plan(k.scene, o);
        const Reference d = displacement(plan, k.future);
        char line[256];
        std::snprintf(line, sizeof line, "%-7s %-30.30s %-21s ADE %.6f m (ref %.6f, diff %+.2e)  FDE %.6f m (ref %.6f, diff %+.2e)",
                      isa_str.c_str(), kernel_path.c_str(), k.name.c_str(), d.ade, k.ref.ade, d.ade - k.ref.ade,
                      d.fde, k.ref.fde, d.fde - k.ref.fde);
        MESSAGE(line);
        CHECK_MESSAGE(std::fabs(d.ade - k.ref.ade) <= kTolMetres,
                      "ADE " << d.ade << " m, expected metrics.json's " << k.ref.ade << " +- " << kTolMetres);
        CHECK_MESSAGE(std::fabs(d.fde - k.ref.fde) <= kTolMetres,
                      "FDE " << d.fde << " m, expected metrics.json's " << k.ref.fde << " +- " << kTolMetres);
        ++runs;
      }
      CHECK(kernels::isa_calls(isa) > calls);  // the path under test really ran
    }
  }
  kernels::force_isa(before);
  CHECK(runs >= 4);
}
