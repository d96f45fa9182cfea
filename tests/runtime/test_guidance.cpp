// Guidance (include/dfp/guidance.h, docs/guidance.md): the interface on every
// architecture (what a guidance is shown, that its delta lands in the plan,
// the opt-out of the last evaluation, the per-plan results, no change
// without one), and the built-ins on the demo model's held-out scenes
// (examples/models/dfp_demo: a trained DFP, so a plan has structure): stop
// bounds the terminal distance by v^2 / (2 decel), centerline brings the plan
// nearer the route's centre line, start moves a standstill plan off; bad
// parameters give named errors.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "runtime/core/schedule.h"
#include "tests/common/cases.h"
#include "tests/common/fp_case.h"

using namespace dfp;

namespace {

std::string demo(const std::string& rel) { return std::string(DFP_DEMO_DIR) + "/" + rel; }

std::shared_ptr<const Model> demo_model() {
  static std::shared_ptr<const Model> m = [] {
    const auto bytes = test::export_dir(DFP_DEMO_DIR);
    return Model::from_bytes(bytes.data(), bytes.size(), "dfp_demo");
  }();
  return m;
}

// A golden case's model; "fp_small_euler": Flow Planner with the Euler method.
std::shared_ptr<const Model> golden_model(const std::string& name) {
  if (name == "fp_small_euler") return test::fp_model(test::fp_config(OdeMethod::euler));
  return name == "fp_small" ? test::fp_model(test::fp_config()) : test::load_case(name);
}

bool same_bits(const Plan& a, const Plan& b) {
  if (a.ego.size() != b.ego.size() || a.neighbors.size() != b.neighbors.size()) return false;
  auto eq = [](const std::vector<TrajectoryPoint>& x, const std::vector<TrajectoryPoint>& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(TrajectoryPoint)) == 0;
  };
  if (!eq(a.ego, b.ego)) return false;
  for (std::size_t i = 0; i < a.neighbors.size(); ++i)
    if (!eq(a.neighbors[i], b.neighbors[i])) return false;
  return a.ego_norm == b.ego_norm;
}

// Records what it is shown; changes nothing, or adds `shift_y` metres to
// every point's y at the last evaluation.
struct Recorder : Guidance {
  bool last_too = true;
  float shift_y = 0;
  std::vector<GuidanceStep> steps;
  std::vector<std::vector<float>> seen;
  const char* name() const override { return "recorder"; }
  bool guides_last() const override { return last_too; }
  bool guide(const GuidanceStep& s, float* delta) override {
    steps.push_back(s);
    seen.emplace_back(s.trajectory, s.trajectory + std::size_t(s.points) * 4);
    if (shift_y == 0 || !s.last) return false;
    for (int k = 0; k < s.points; ++k) delta[4 * k + 1] = shift_y;
    return true;
  }
};

double speed(const Scene& s) {
  const float* e = s.find("ego_current_state")->data.data();
  return std::hypot(double(e[4]), double(e[5]));
}

// Mean over the plan's points of the distance to the nearest segment of the
// route lanes' centre polylines (points whose first 8 features are not all zero).
double mean_route_distance(const Plan& p, const Scene& s, const Config& c) {
  const float* r = s.find("route_lanes")->data.data();
  double sum = 0;
  for (const auto& q : p.ego) {
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < c.route_num; ++i)
      for (int j = 0; j + 1 < c.route_len; ++j) {
        const float* a = r + (std::size_t(i) * c.route_len + j) * kLaneFeatures;
        const float* b = a + kLaneFeatures;
        auto valid = [](const float* f) {
          for (int k = 0; k < 8; ++k)
            if (f[k] != 0) return true;
          return false;
        };
        if (!valid(a) || !valid(b)) continue;
        const double ex = b[0] - a[0], ey = b[1] - a[1], l2 = ex * ex + ey * ey;
        if (l2 == 0) continue;
        const double u = std::clamp(((q.x - a[0]) * ex + (q.y - a[1]) * ey) / l2, 0.0, 1.0);
        best = std::min(best, std::hypot(q.x - (a[0] + u * ex), q.y - (a[1] + u * ey)));
      }
    sum += best;
  }
  return sum / double(p.ego.size());
}

// f(i, scene, planner, options, free) for each demo scene i: the options
// carry the reference's tape, `free` is the scene's plan without guidance.
template <class F>
void each_demo_scene(F&& f) {
  auto model = demo_model();
  const NoiseTape tape = test::read_noise_tape(demo("noise.npz"));
  Planner planner(model);
  for (int i = 0; i < 4; ++i) {
    CAPTURE(i);
    const Scene scene = Scene::from_npz(demo("scene_" + std::to_string(i) + ".npz"), model->config());
    PlanOptions o;
    o.noise = &tape;
    const Plan free = planner.plan(scene, o);
    f(i, scene, planner, o, free);
  }
}

std::string error_of(const std::string& spec) {
  try {
    make_guidance(spec);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("guidance interface, every architecture: a guidance that changes nothing leaves the plan bit-identical; "
          "it sees every evaluation's time, noise level and the de-normalised prediction; its delta lands in the plan") {
  for (const std::string name : {"dfp_small", "dp_small", "fp_small", "fp_small_euler"}) {
    CAPTURE(name);
    auto model = golden_model(name);
    const Config& c = model->config();
    const std::string dir = name == "fp_small_euler" ? "fp_small" : name;
    const Scene scene = Scene::from_npz(test::data(dir + "/scene_1.npz"), c);
    Planner planner(model);
    PlanOptions o;
    o.seed = 3;
    Trace trace;
    o.trace = &trace;
    const Plan plain = planner.plan(scene, o);
    CHECK(plain.guidance.empty());
    const std::vector<double> eval_t = trace.eval_t;
    o.trace = nullptr;

    Recorder rec;
    o.guidance = {&rec};
    PhaseTimes prof;
    o.profile = &prof;
    const Plan watched = planner.plan(scene, o);
    CHECK(same_bits(plain, watched));
    REQUIRE(watched.guidance.size() == 1);
    CHECK(watched.guidance[0].name == "recorder");
    CHECK(!watched.guidance[0].triggered);
    CHECK(watched.guidance[0].calls == 0);
    CHECK(prof.guidance > 0);  // its own phase
    // One call per evaluation, in order, with the sampler's times.
    REQUIRE(rec.steps.size() == eval_t.size());
    for (std::size_t k = 0; k < rec.steps.size(); ++k) {
      const GuidanceStep& s = rec.steps[k];
      CAPTURE(k);
      CHECK(s.call == int(k));
      CHECK(s.calls == int(eval_t.size()));
      CHECK(s.last == (k + 1 == eval_t.size()));
      CHECK(s.points == c.future_len);
      CHECK(s.t == doctest::Approx(eval_t[k]).epsilon(1e-7));
      const double noise = c.arch == Arch::fp ? 1.0 - s.t : Schedule::sigma(s.t);
      CHECK(s.noise_level == doctest::Approx(noise).epsilon(1e-6));
      CHECK(s.route_lanes != nullptr);
      CHECK(s.route_num == c.route_num);
      CHECK((s.ego_current_state != nullptr) == (c.arch != Arch::fp));  // a Flow Planner scene carries none
    }
    // DFP, DP: the last evaluation's prediction is the plan, bit for bit.
    if (c.arch != Arch::fp) {
      const std::vector<float>& last = rec.seen.back();
      for (int k = 0; k < c.future_len; ++k) {
        CHECK(last[4 * k] == plain.ego[k].x);
        CHECK(last[4 * k + 1] == plain.ego[k].y);
        CHECK(last[4 * k + 2] == plain.ego[k].cos_h);
        CHECK(last[4 * k + 3] == plain.ego[k].sin_h);
      }
    }
    // Without it again: bit-identical, its phase 0.
    o.guidance.clear();
    const Plan again = planner.plan(scene, o);
    CHECK(same_bits(plain, again));
    CHECK(prof.guidance == 0);
    // The opt-out: never called at the last evaluation.
    Recorder early;
    early.last_too = false;
    o.guidance = {&early};
    planner.plan(scene, o);
    CHECK(early.steps.size() + 1 == eval_t.size());
    for (const auto& s : early.steps) CHECK(!s.last);
    // A delta at the last evaluation only: DFP and DP plan y + 1 m exactly
    // (the rounding of the normalised round trip), and so does Flow Planner
    // with Euler (its last prediction is the result); its default midpoint
    // method's last evaluation, at t = 1 - dt/2, moves the state by
    // dt * delta / (1 - t), twice the delta (docs/guidance.md).
    Recorder shift;
    shift.shift_y = 1.0f;
    o.guidance = {&shift};
    const Plan shifted = planner.plan(scene, o);
    REQUIRE(shifted.guidance.size() == 1);
    CHECK(shifted.guidance[0].triggered);
    CHECK(shifted.guidance[0].calls == 1);
    const double expect = c.arch == Arch::fp && c.sampler.ode_method == OdeMethod::midpoint ? 2.0 : 1.0;
    for (int k = 0; k < c.future_len; ++k) {
      CHECK(shifted.ego[k].x == plain.ego[k].x);  // no delta on x
      CHECK(std::fabs(double(shifted.ego[k].y) - double(plain.ego[k].y) - expect) < 1e-4);
    }
    for (std::size_t n = 0; n < shifted.neighbors.size(); ++n)  // DP: the neighbours are not guided
      CHECK(std::memcmp(shifted.neighbors[n].data(), plain.neighbors[n].data(),
                        plain.neighbors[n].size() * sizeof(TrajectoryPoint)) == 0);
  }
}

TEST_CASE("guidance: on the planner and per plan, in that order; limits and null entries are named errors; a "
          "failing guidance leaves the caller's Plan as it was") {
  auto model = demo_model();
  const Config& c = model->config();
  const Scene scene = Scene::from_npz(demo("scene_0.npz"), c);
  Planner planner(model);
  StopGuidance stop(2.5);
  CenterlineGuidance centre(1.0);
  planner.set_guidance({&stop});
  PlanOptions o;
  o.guidance = {&centre};
  Plan p = planner.plan(scene, o);
  REQUIRE(p.guidance.size() == 2);
  CHECK(p.guidance[0].name == "stop");
  CHECK(p.guidance[1].name == "centerline");
  CHECK(p.guidance[0].triggered);
  CHECK(p.guidance[1].triggered);
  planner.set_guidance({});
  o.guidance.clear();
  CHECK(planner.plan(scene, o).guidance.empty());

  std::vector<Guidance*> many(17, &stop);
  CHECK_THROWS_WITH(planner.set_guidance(many), "Planner::set_guidance: 17 guidances, expected at most 16");
  CHECK_THROWS_WITH(planner.set_guidance({&stop, nullptr}), "Planner::set_guidance: guidance[1] is null");
  o.guidance = {nullptr};
  CHECK_THROWS_WITH(planner.plan(scene, o), "plan: PlanOptions::guidance[0] is null");
  planner.set_guidance(std::vector<Guidance*>(10, &stop));
  o.guidance = std::vector<Guidance*>(7, &centre);
  CHECK_THROWS_WITH(planner.plan(scene, o),
                    "plan: 10 guidances of the planner and 7 of the plan, expected at most 16 in all");
  planner.set_guidance({});

  // A guidance that throws, and one whose delta is not finite: the plan
  // fails, the caller's Plan is untouched.
  struct Bad : Guidance {
    bool nan = false;
    const char* name() const override { return "bad"; }
    bool guide(const GuidanceStep& s, float* delta) override {
      if (!nan) throw Error("bad guidance");
      if (s.call == 2) delta[4 * 7 + 1] = std::numeric_limits<float>::quiet_NaN();
      return true;
    }
  } bad;
  Plan keep = planner.plan(scene, {});
  const Plan before = keep;
  o.guidance = {&bad};
  CHECK_THROWS_WITH(planner.plan(scene, o, keep), "bad guidance");
  bad.nan = true;
  CHECK_THROWS_WITH(planner.plan(scene, o, keep),
                    "guidance 'bad': delta of point 7 feature 1 at evaluation 2 is not finite, expected a finite change");
  CHECK(same_bits(keep, before));

  // stop needs the ego's speed: a Flow Planner scene without ego_current_state.
  auto fp = golden_model("fp_small");
  Planner fplan(fp);
  Scene fs = Scene::from_npz(test::data("fp_small/scene_1.npz"), fp->config());
  CHECK(fs.find("ego_current_state") == nullptr);
  o.guidance = {&stop};
  CHECK_THROWS_WITH(fplan.plan(fs, o),
                    "guidance 'stop': the scene has no ego_current_state (features 4, 5: vx, vy, m/s, give the ego's "
                    "speed; a Flow Planner scene must carry it too)");
  std::vector<float> ego(kEgoFeatures, 0.0f);
  ego[2] = 1, ego[4] = 6;  // 6 m/s: stop within 7.2 m at 2.5 m/s^2
  fs.set("ego_current_state", ego, {kEgoFeatures});
  const Plan fstop = fplan.plan(fs, o);
  CHECK(fstop.guidance[0].triggered);
}

TEST_CASE("guidance is deterministic: the same bits twice and on 1 and 2 threads") {
  auto model = demo_model();
  const Scene scene = Scene::from_npz(demo("scene_1.npz"), model->config());
  auto stop = make_guidance("stop:decel=2.5");
  auto centre = make_guidance("centerline:weight=0.5");
  PlanOptions o;
  o.seed = 11;
  o.guidance = {centre.get(), stop.get()};
  PlannerOptions one;
  one.threads = 1;
  Planner p1(model, one), p2(model);
  const Plan a = p2.plan(scene, o), b = p2.plan(scene, o), s = p1.plan(scene, o);
  CHECK(same_bits(a, b));
  CHECK(same_bits(a, s));
}

TEST_CASE("stop: on every demo scene whose unguided plan goes farther, every point of the plan, the last one "
          "included, lies within v^2 / (2 decel) + 1e-3 m of the ego") {
  int farther = 0;
  each_demo_scene([&](int i, const Scene& scene, Planner& planner, PlanOptions& o, const Plan& free) {
    for (const double decel : {2.5, 6.0}) {
      CAPTURE(decel);
      StopGuidance stop(decel);
      o.guidance = {&stop};
      const Plan p = planner.plan(scene, o);
      const double v = speed(scene), limit = v * v / (2 * decel);
      const double end = std::hypot(p.ego.back().x, p.ego.back().y);
      MESSAGE("scene " << i << " v " << v << " m/s decel " << decel << ": limit " << limit << " m, unguided terminal "
                       << std::hypot(free.ego.back().x, free.ego.back().y) << " m, guided terminal " << end << " m");
      REQUIRE(std::hypot(free.ego.back().x, free.ego.back().y) > limit);  // the unguided plan goes farther
      ++farther;
      CHECK(p.guidance[0].triggered);
      CHECK(end <= limit + 1e-3);
      double farthest = 0;
      for (const auto& q : p.ego) farthest = std::max(farthest, std::hypot(double(q.x), double(q.y)));
      CHECK(farthest <= limit + 1e-3);  // no point beyond it either
      // With centerline ahead of it, stop's bound still holds (it runs last).
      CenterlineGuidance centre(1.0);
      o.guidance = {&centre, &stop};
      const Plan both = planner.plan(scene, o);
      for (const auto& q : both.ego) CHECK(std::hypot(double(q.x), double(q.y)) <= limit + 1e-3);
    }
  });
  CHECK(farther == 8);  // every scene (the stopped one: limit 0) at 2.5 and at 6 m/s^2
}

TEST_CASE("centerline: on the demo scenes with a route the mean distance to the route's centre line drops; without "
          "a route nothing changes") {
  each_demo_scene([&](int i, const Scene& scene, Planner& planner, PlanOptions& o, const Plan& free) {
    const Config& c = planner.model().config();
    for (const double weight : {0.3, 1.0}) {
      CenterlineGuidance centre(weight);
      o.guidance = {&centre};
      const Plan p = planner.plan(scene, o);
      if (i == 3) {  // stopped_no_route
        CHECK(!p.guidance[0].triggered);
        CHECK(same_bits(p, free));
        continue;
      }
      const double before = mean_route_distance(free, scene, c), after = mean_route_distance(p, scene, c);
      MESSAGE("scene " << i << " weight " << weight << ": mean distance to the route centre line " << before
                       << " m -> " << after << " m");
      CHECK(p.guidance[0].triggered);
      CHECK(after < 0.7 * before);
      if (weight == 1.0) CHECK(after < 0.05);  // the last evaluation puts every point on the line
    }
  });
}


// centerline's search (runtime/core/guidance.cpp) prunes lanes and segments
// by their boxes; the reference below computes every segment of every lane,
// the lanes in order of their box's distance, then their index (the order
// the built-in's result is defined by), the nearest kept on a strict <. The
// deltas must be the same bits: on random routes with padded lanes and
// repeated points, and on points placed on route vertices (ties between
// two segments), near the route and far from it.
namespace {
std::vector<float> centerline_reference(const GuidanceStep& s, double weight) {
  constexpr int kF = 12;
  std::vector<float> delta(std::size_t(s.points) * 4, 0.0f);
  struct Lane {
    int index, n;
    double x0, x1, y0, y1;
  };
  std::vector<Lane> lanes;
  for (int i = 0; i < s.route_num; ++i) {
    const float* lane = s.route_lanes + std::size_t(i) * s.route_len * kF;
    Lane l{i, 0, INFINITY, -INFINITY, INFINITY, -INFINITY};
    auto valid = [&](int n) {
      for (int f = 0; f < 8; ++f)
        if (lane[n * kF + f] != 0.0f) return true;
      return false;
    };
    for (; l.n < s.route_len && valid(l.n); ++l.n) {
      const double x = lane[l.n * kF], y = lane[l.n * kF + 1];
      l.x0 = std::min(l.x0, x), l.x1 = std::max(l.x1, x), l.y0 = std::min(l.y0, y), l.y1 = std::max(l.y1, y);
    }
    if (l.n >= 2) lanes.push_back(l);
  }
  for (int k = 0; k < s.points; ++k) {
    const double x = s.trajectory[4 * k], y = s.trajectory[4 * k + 1];
    auto box = [&](const Lane& l) {
      const double bx = std::max({l.x0 - x, 0.0, x - l.x1}), by = std::max({l.y0 - y, 0.0, y - l.y1});
      return bx * bx + by * by;
    };
    std::vector<Lane> order = lanes;
    std::stable_sort(order.begin(), order.end(), [&](const Lane& a, const Lane& b) { return box(a) < box(b); });
    double best = INFINITY, qx = 0, qy = 0, dx = 0, dy = 0;
    for (const Lane& l : order) {
      const float* lane = s.route_lanes + std::size_t(l.index) * s.route_len * kF;
      for (int j = 0; j + 1 < l.n; ++j) {
        const double ax = lane[j * kF], ay = lane[j * kF + 1];
        const double ex = lane[(j + 1) * kF] - ax, ey = lane[(j + 1) * kF + 1] - ay;
        const double len2 = ex * ex + ey * ey;
        if (len2 <= 0) continue;
        const double u = std::clamp(((x - ax) * ex + (y - ay) * ey) / len2, 0.0, 1.0);
        const double cx = ax + u * ex, cy = ay + u * ey;
        const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        if (d2 < best) {
          const double len = std::sqrt(len2);
          best = d2, qx = cx, qy = cy, dx = ex / len, dy = ey / len;
        }
      }
    }
    const double ox = qx - x, oy = qy - y, along = ox * dx + oy * dy;
    const double lx = ox - along * dx, ly = oy - along * dy;
    if (lx == 0 && ly == 0) continue;
    delta[std::size_t(4 * k)] = float(weight * lx);
    delta[std::size_t(4 * k + 1)] = float(weight * ly);
  }
  return delta;
}
}  // namespace

TEST_CASE("centerline: the pruned search gives the exhaustive search's deltas bit for bit") {
  constexpr int kRouteNum = 6, kRouteLen = 20, kF = 12, kPoints = 80;
  std::uint64_t state = 7;
  auto uniform = [&](double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * double(state >> 11) / double(1ULL << 53);
  };
  int compared = 0, moved = 0;
  for (int trial = 0; trial < 200; ++trial) {
    CAPTURE(trial);
    std::vector<float> route(std::size_t(kRouteNum) * kRouteLen * kF, 0.0f);
    double x = uniform(-20, 20), y = uniform(-20, 20), h = uniform(-3.14, 3.14);
    for (int i = 0; i < kRouteNum; ++i) {
      const int n = trial % 7 == 0 && i == 2 ? 0 : int(uniform(2, kRouteLen + 0.99));  // a padded lane now and then
      for (int j = 0; j < n; ++j) {
        float* p = &route[(std::size_t(i) * kRouteLen + std::size_t(j)) * kF];
        if (j > 0 && uniform(0, 1) < 0.1) {  // a repeated point: a segment of length 0
          std::memcpy(p, p - kF, sizeof(float) * kF);
          continue;
        }
        h += uniform(-0.3, 0.3), x += 3 * std::cos(h), y += 3 * std::sin(h);
        p[0] = float(x), p[1] = float(y), p[2] = float(std::cos(h)), p[3] = float(std::sin(h));
      }
    }
    std::vector<float> traj(std::size_t(kPoints) * 4, 0.0f);
    const double spread = trial % 2 ? 3.0 : 60.0;  // near the route, and far from it
    for (int k = 0; k < kPoints; ++k) {
      const int i = int(uniform(0, kRouteNum)), j = int(uniform(0, kRouteLen));
      const float* v = &route[(std::size_t(i) * kRouteLen + std::size_t(j)) * kF];
      if (k % 5 == 0 && (v[0] != 0.0f || v[1] != 0.0f)) {  // on a vertex
        traj[std::size_t(4 * k)] = v[0], traj[std::size_t(4 * k + 1)] = v[1];
      } else {
        traj[std::size_t(4 * k)] = float(x + uniform(-spread, spread) - 30 * std::cos(h));
        traj[std::size_t(4 * k + 1)] = float(y + uniform(-spread, spread) - 30 * std::sin(h));
      }
      traj[std::size_t(4 * k + 2)] = 1.0f;
    }
    GuidanceStep s;
    s.calls = 1, s.last = true, s.points = kPoints, s.trajectory = traj.data();
    s.route_lanes = route.data(), s.route_num = kRouteNum, s.route_len = kRouteLen;
    CenterlineGuidance g(0.7);
    std::vector<float> got(traj.size(), 0.0f);
    const bool changed = g.guide(s, got.data());
    const std::vector<float> want = centerline_reference(s, 0.7);
    bool any = false;
    for (float d : want) any = any || d != 0.0f;
    CHECK(changed == any);
    CHECK(std::memcmp(got.data(), want.data(), sizeof(float) * want.size()) == 0);
    ++compared, moved += any;
  }
  CHECK(compared == 200);
  CHECK(moved > 150);
}
TEST_CASE("start: from standstill the plan's last point is at least `distance` ahead; a moving ego is untouched") {
  each_demo_scene([&](int, const Scene& scene, Planner& planner, PlanOptions& o, const Plan& free) {
    StartGuidance start(40.0);
    o.guidance = {&start};
    const Plan p = planner.plan(scene, o);
    if (speed(scene) > 0.5) {
      CHECK(!p.guidance[0].triggered);
      CHECK(same_bits(p, free));
      return;
    }
    REQUIRE(free.ego.back().x < 40);  // the stopped scene's unguided plan ends short of 40 m
    CHECK(p.guidance[0].triggered);
    CHECK(p.ego.back().x >= 40 - 1e-3);
  });
}

TEST_CASE("guidance parameters: bad names, parameters and values are named errors") {
  CHECK(error_of("stop") == "guidance 'stop': missing parameter 'decel' (the deceleration in m/s^2, 0 < decel <= 20)");
  CHECK(error_of("stop:decel=0") == "guidance 'stop': decel = 0: expected 0 < decel <= 20 (m/s^2)");
  CHECK(error_of("stop:decel=-2.5") == "guidance 'stop': decel = -2.5: expected 0 < decel <= 20 (m/s^2)");
  CHECK(error_of("stop:decel=25") == "guidance 'stop': decel = 25: expected 0 < decel <= 20 (m/s^2)");
  CHECK(error_of("stop:decel=nan") == "guidance 'stop': decel = nan: expected 0 < decel <= 20 (m/s^2)");
  CHECK(error_of("stop:decel=fast") == "guidance 'stop': decel = 'fast' is not a number");
  CHECK(error_of("stop:decel=2.5x") == "guidance 'stop': decel = '2.5x' is not a number");
  CHECK(error_of("stop:dec=2.5") == "guidance 'stop': unknown parameter 'dec' (stop takes decel, last)");
  CHECK(error_of("stop:decel=1,decel=2") == "guidance 'stop': parameter 'decel' given twice");
  CHECK(error_of("stop:decel") == "guidance 'stop': 'decel' is not key=value (stop takes decel, last)");
  CHECK(error_of("stop:decel=2,last=2") == "guidance 'stop': last = 2: expected 0 or 1 (guide the last evaluation)");
  CHECK(error_of("brake:decel=2") ==
        "guidance 'brake': unknown guidance (expected stop, centerline or start, as name:key=value,...)");
  CHECK(error_of("centerline:weight=1.5") ==
        "guidance 'centerline': weight = 1.5: expected 0 < weight <= 1 (the fraction of the lateral offset removed "
        "per evaluation)");
  CHECK(error_of("centerline") == "guidance 'centerline': missing parameter 'weight' (0 < weight <= 1)");
  CHECK(error_of("start:distance=0") == "guidance 'start': distance = 0: expected 0 < distance <= 200 (m)");
  CHECK(error_of("start:distance=5,standstill=-1") ==
        "guidance 'start': standstill = -1: expected 0 <= standstill <= 5 (m/s)");
  CHECK(error_of("start:distance=5,speed=1") ==
        "guidance 'start': unknown parameter 'speed' (start takes distance, standstill, last)");
  CHECK_THROWS_WITH(StopGuidance(0.0), "guidance 'stop': decel = 0: expected 0 < decel <= 20 (m/s^2)");
  // Good ones.
  auto g = make_guidance("stop:decel=2.5,last=0");
  CHECK(std::string(g->name()) == "stop");
  CHECK(!g->guides_last());
  CHECK(make_guidance("centerline:weight=1")->guides_last());
  CHECK(std::string(make_guidance("start:distance=5,standstill=0.2")->name()) == "start");
}
