// What every architecture's sampling shares (runtime/core/session.h): the
// start of encode (the scene validated and normalised), the start of the
// sampler (its inputs checked), denoise()'s checks of the plan, and the
// guidances run on each prediction (include/dfp/guidance.h,
// docs/guidance.md).
#include <chrono>
#include <cmath>
#include <cstring>

#include <dfp/error.h>
#include "runtime/core/input_checks.h"
#include "runtime/core/session.h"
#include "runtime/core/session_util.h"

namespace dfp {

using session_util::Clock;
using session_util::ms_since;

Clock::time_point Session::begin_encode(const Scene& scene, const PlanOptions& opt) {
  block_trace_ = opt.trace;
  if (block_trace_) block_trace_->blocks.clear();
  PhaseTimes* prof = opt.profile;
  encoded_ = false;
  scene.validate(c_);
  auto t = Clock::now();
  keep_guidance_scene(scene);
  normalise(scene);
  if (prof) prof->normalise = ms_since(t);
  return t;
}

void Session::set_guidance(const std::vector<Guidance*>& list) {
  if (list.size() > std::size_t(kMaxGuidances))
    throw Error("Planner::set_guidance: " + std::to_string(list.size()) + " guidances, expected at most " +
                std::to_string(kMaxGuidances));
  for (std::size_t i = 0; i < list.size(); ++i)
    if (!list[i]) throw Error("Planner::set_guidance: guidance[" + std::to_string(i) + "] is null");
  planner_guidance_.assign(list.begin(), list.end());  // reserved for kMaxGuidances: no allocation
}

void Session::keep_guidance_scene(const Scene& scene) {
  // The raw ego state (validated for DFP and DP; Flow Planner reads no ego
  // key, so its scene's is kept only when it has the shape and is finite)
  // and the raw route (validated for every architecture).
  const SceneArray* e = scene.find("ego_current_state");
  g_has_ego_ = e && e->data.size() == std::size_t(kEgoFeatures);
  for (int i = 0; g_has_ego_ && i < kEgoFeatures; ++i) g_has_ego_ = std::isfinite(e->data[std::size_t(i)]);
  if (g_has_ego_) std::memcpy(g_ego_.data(), e->data.data(), sizeof(float) * kEgoFeatures);
  const SceneArray* r = scene.find("route_lanes");
  std::memcpy(g_route_.data(), r->data.data(), sizeof(float) * g_route_.size());
}

void Session::begin_guidance(const PlanOptions& opt, Plan& out) {
  const std::size_t n = planner_guidance_.size() + opt.guidance.size();
  if (n > std::size_t(kMaxGuidances))
    throw Error("plan: " + std::to_string(planner_guidance_.size()) + " guidances of the planner and " +
                std::to_string(opt.guidance.size()) + " of the plan, expected at most " +
                std::to_string(kMaxGuidances) + " in all");
  guidance_count_ = 0;
  for (Guidance* g : planner_guidance_) guidance_[guidance_count_++] = g;
  for (std::size_t i = 0; i < opt.guidance.size(); ++i) {
    if (!opt.guidance[i]) throw Error("plan: PlanOptions::guidance[" + std::to_string(i) + "] is null");
    guidance_[guidance_count_++] = opt.guidance[i];
  }
  out.guidance.resize(std::size_t(guidance_count_));  // the same count as last time: no allocation
  for (int i = 0; i < guidance_count_; ++i) {
    GuidanceResult& r = out.guidance[std::size_t(i)];
    r.name = guidance_[i]->name();  // reuses the string's storage
    r.triggered = false;
    r.calls = 0;
  }
}

bool Session::run_guidance(int call, int calls, double t, double noise_level, Plan& out) {
  const int F = c_.future_len;
  const std::size_t F4 = std::size_t(F) * 4;
  const Normalizer& s = c_.state_normalizer[0];
  float* traj = g_traj_.data();
  float* delta = g_delta_.data();
  float* sum = g_sum_.data();
  for (int i = 0; i < F; ++i) session_util::denormalise_point(g_norm_.data() + 4 * i, s, traj + 4 * i);
  GuidanceStep step;
  step.call = call, step.calls = calls, step.last = call == calls - 1;
  step.t = t, step.noise_level = noise_level;
  step.points = F, step.trajectory = traj;
  step.ego_current_state = g_has_ego_ ? g_ego_.data() : nullptr;
  step.route_lanes = g_route_.data(), step.route_num = c_.route_num, step.route_len = c_.route_len;
  bool any = false;
  for (int i = 0; i < guidance_count_; ++i) {
    Guidance* g = guidance_[i];
    if (step.last && !g->guides_last()) continue;
    std::memset(delta, 0, sizeof(float) * F4);
    if (!g->guide(step, delta)) continue;
    for (std::size_t j = 0; j < F4; ++j)
      if (!std::isfinite(delta[j]))
        throw Error(std::string("guidance '") + g->name() + "': delta of point " + std::to_string(j / 4) +
                    " feature " + std::to_string(j % 4) + " at evaluation " + std::to_string(call) +
                    " is not finite, expected a finite change");
    if (!any) std::memset(sum, 0, sizeof(float) * F4);
    for (std::size_t j = 0; j < F4; ++j) traj[j] += delta[j], sum[j] += delta[j];
    GuidanceResult& r = out.guidance[std::size_t(i)];
    r.triggered = true;
    ++r.calls;
    any = true;
  }
  if (!any) return false;
  for (std::size_t j = 0; j < F4; ++j) sum[j] /= s.std[j % 4];  // into normalised units
  return true;
}

Session::SamplerInputs Session::begin_denoise(const PlanOptions& opt) const {
  const Config& c = c_;
  if (!encoded_) throw Error("denoise: no encoded scene (call encode() first; a failed encode() clears it)");
  SamplerInputs in;
  in.steps = opt.steps.value_or(c.sampler.steps);
  if (in.steps < 1 || in.steps > max_steps_)
    throw Error("plan: steps = " + std::to_string(in.steps) + ": expected 1 .. " + std::to_string(max_steps_) +
                " (PlannerOptions::max_steps)");
  in.cfg_weight = opt.cfg_weight.value_or(c.sampler.cfg_weight);
  // Flow Planner anneals no history: PlanOptions' beta is ignored, the
  // model's (checked on load) stands in.
  in.history_anneal_beta =
      c.arch == Arch::fp ? c.sampler.history_anneal_beta : opt.history_anneal_beta.value_or(c.sampler.history_anneal_beta);
  in.init_noise_std = opt.init_noise_std.value_or(c.sampler.init_noise_std);
  check_plan_inputs(c, in.steps, in.cfg_weight, in.history_anneal_beta, in.init_noise_std, opt.noise);
  return in;
}

void Session::denoise(const PlanOptions& opt, Plan& out) {
  // Into the session's own plan, copied to the caller's only once it passed
  // check_plan_output: a plan that throws leaves the caller's Plan as it was.
  // The copy reuses the caller's storage (no allocation once it is sized).
  sample(opt, staged_);
  block_trace_ = nullptr;
  check_plan_output(staged_);
  out.ego = staged_.ego;
  out.neighbors = staged_.neighbors;
  out.ego_norm = staged_.ego_norm;
  out.guidance = staged_.guidance;
}

void Session::trace_block(const std::string& name, const float* x, std::size_t n) {
  if (block_trace_) block_trace_->blocks.push_back({name, std::vector<float>(x, x + n)});
}

}  // namespace dfp
