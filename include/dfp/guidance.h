// Guidance: gradient-free corrections of the planner's prediction of the
// clean trajectory, applied between the sampler's steps (docs/guidance.md:
// the interface, the built-ins' definitions, parameters and tolerances).
//
//   auto stop = dfp::make_guidance("stop:decel=2.5");   // or dfp::StopGuidance(2.5)
//   dfp::PlanOptions o;
//   o.guidance = {stop.get()};                           // this plan (Planner::set_guidance: every plan)
//   planner.plan(scene, o, plan);                        // plan.guidance[0].triggered
//
// After every denoiser evaluation (the plan's last one included unless the
// guidance opts out) the sampler hands each guidance, in order, the CFG-fused
// prediction of the clean trajectory (DFP, DP: x0; Flow Planner: the
// predicted endpoint x1 of the flow), de-normalised: F points of x, y
// (metres, the scene's ego frame), cos h, sin h. A guidance writes a delta in
// the same units and returns true, or returns false (no change). The next
// guidance sees the prediction with the earlier deltas added; the sampler
// then adds the sum, divided by the state normaliser's std (normalised
// units), to the prediction and goes on. guide() runs on the thread that
// called plan(), must not allocate if the plan is to allocate nothing, and
// may throw (the plan then fails and the caller's Plan is left as it was).
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <dfp/export.h>

namespace dfp {

// What a guidance sees at one evaluation.
struct GuidanceStep {
  int call = 0;       // 0-based evaluation of this plan
  int calls = 0;      // evaluations this plan makes (DFP/DP: steps + 1; Flow Planner: steps, x2 for midpoint)
  bool last = false;  // call == calls - 1
  // DFP/DP: the diffusion time (1 = noise .. t_0 = 1e-3) and the noise
  // level sigma(t) = sqrt(1 - a(t)^2). Flow Planner: the flow time (0 =
  // noise .. < 1) and 1 - t.
  double t = 0, noise_level = 0;
  int points = 0;                     // F (80)
  const float* trajectory = nullptr;  // [points][4]: x, y (m, ego frame), cos h, sin h
  // From the scene of the last encode, raw (docs/scene.md): the ego's
  // current state [10] (x, y, cos h, sin h, vx, vy, ...; nullptr when the
  // scene has none, as a Flow Planner scene may), and route_lanes
  // [route_num][route_len][12] (padding rows zero).
  const float* ego_current_state = nullptr;
  const float* route_lanes = nullptr;
  int route_num = 0, route_len = 0;
};

class DFP_EXPORT Guidance {
 public:
  virtual ~Guidance() = default;
  // The name Plan::guidance reports ("stop", ...).
  virtual const char* name() const = 0;
  // false: not called at the plan's last evaluation (the plan then need not obey it).
  virtual bool guides_last() const { return true; }
  // delta[points][4] is zero on entry; return true when it was written.
  virtual bool guide(const GuidanceStep& step, float* delta) = 0;
};

// The most guidances a plan takes (the planner's and the plan's together).
constexpr int kMaxGuidances = 16;

// ---- built-ins (definitions: docs/guidance.md) -----------------------------

// stop: limit the plan to the stopping distance v^2 / (2 decel) from the
// ego's current speed v = |(vx, vy)| of ego_current_state: from the first
// point farther than that from the ego (straight-line distance) on, every
// point is moved to where the path crosses that distance. decel in m/s^2,
// 0 < decel <= 20.
class DFP_EXPORT StopGuidance : public Guidance {
 public:
  explicit StopGuidance(double decel, bool guide_last = true);
  const char* name() const override { return "stop"; }
  bool guides_last() const override { return last_; }
  bool guide(const GuidanceStep& step, float* delta) override;
  double decel() const { return decel_; }

 private:
  double decel_;
  bool last_;
};

// centerline: pull every predicted point toward the route lanes' centre
// line, by `weight` (0 < weight <= 1) of its lateral offset from the
// nearest centre-line segment (1: onto the line). No route: no change.
class DFP_EXPORT CenterlineGuidance : public Guidance {
 public:
  explicit CenterlineGuidance(double weight, bool guide_last = true);
  const char* name() const override { return "centerline"; }
  bool guides_last() const override { return last_; }
  bool guide(const GuidanceStep& step, float* delta) override;
  double weight() const { return weight_; }

 private:
  double weight_;
  bool last_;
  // Per route lane: valid points and bounding box, then whether there is a
  // route; made at a plan's first evaluation (grown once: no allocation after).
  std::vector<double> lanes_;
  const float* route_seen_ = nullptr;
  std::vector<int> order_;       // per point: the lanes by distance to their box
  std::vector<double> box_d2_;
};

// start: from standstill (the ego's speed <= `standstill`, m/s), make the
// plan's last point at least `distance` metres ahead (ego-frame x), adding
// to each point k the shortfall times (k + 1) / F along x. 0 < distance <=
// 200 m, 0 <= standstill <= 5 m/s (default 0.5).
class DFP_EXPORT StartGuidance : public Guidance {
 public:
  explicit StartGuidance(double distance, double standstill = 0.5, bool guide_last = true);
  const char* name() const override { return "start"; }
  bool guides_last() const override { return last_; }
  bool guide(const GuidanceStep& step, float* delta) override;

 private:
  double distance_, standstill_;
  bool last_;
};

// A built-in from its text: "stop:decel=2.5", "centerline:weight=1",
// "start:distance=5,standstill=0.5"; every one also takes last=0|1 (guide
// the last evaluation, default 1). A bad name, parameter or value is a
// dfp::Error naming it and what is expected.
DFP_EXPORT std::unique_ptr<Guidance> make_guidance(std::string_view spec);

}  // namespace dfp
