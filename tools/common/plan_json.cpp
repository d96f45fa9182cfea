#include "tools/common/plan_json.h"

#include <charconv>
#include <cmath>

namespace dfp::tools {

std::string shortest(float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

double json_number(float v) {
  const std::string s = shortest(v);
  double d = 0;
  std::from_chars(s.data(), s.data() + s.size(), d);
  return d;
}

nlohmann::json points_json(const std::vector<TrajectoryPoint>& tr) {
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& p : tr)
    arr.push_back({{"t", json_number(p.t)},
                   {"x", json_number(p.x)},
                   {"y", json_number(p.y)},
                   {"heading", json_number(p.heading)}});
  return arr;
}

nlohmann::json timing_json(const PhaseTimes& t) {
  auto ms = [](double v) { return std::round(v * 1e6) / 1e6; };  // to the nanosecond: 0.154188, not 0.15418800000000002
  nlohmann::json timing = {{"total", ms(t.total)}};
#define DFP_PLAN_PHASE(name, what) timing[#name] = ms(t.name);
#define DFP_CALL_PHASE(name, what)                      \
  {                                                     \
    double sum = 0;                                     \
    for (int k = 0; k < t.calls; ++k) sum += t.name[k]; \
    timing[#name "_sum"] = ms(sum);                     \
    timing[#name "_calls"] = t.calls;                   \
  }
#include <dfp/phases.inc>
  return timing;
}

nlohmann::json plan_document(const Config& c, const Planner& planner, const PlanOptions& opt, const std::string& noise,
                             const Plan& plan, const PhaseTimes& t) {
  const bool dfp = c.arch == Arch::dfp;
  nlohmann::json j;
  j["architecture"] = arch_name(c.arch);
  j["signature"] = c.signature();
  j["seed"] = opt.seed;
  j["units"] = {{"t", "s after the current step"}, {"x", "m, ego frame, forward"}, {"y", "m, ego frame, left"},
                {"heading", "rad, counter-clockwise from x"}, {"timing_ms", "ms"}};
  nlohmann::json sampler = {{"steps", opt.steps.value_or(c.sampler.steps)},
                            {"init_noise_std", json_number(opt.init_noise_std.value_or(c.sampler.init_noise_std))},
                            {"seed", opt.seed},
                            {"noise", noise}};
  if (c.arch == Arch::fp) {
    sampler["cfg_weight"] = json_number(opt.cfg_weight.value_or(c.sampler.cfg_weight));
    sampler["method"] = c.sampler.ode_method == OdeMethod::midpoint ? "midpoint" : "euler";
  }
  if (dfp) {
    sampler["cfg_weight"] = json_number(opt.cfg_weight.value_or(c.sampler.cfg_weight));
    sampler["history_anneal_beta"] = json_number(opt.history_anneal_beta.value_or(c.sampler.history_anneal_beta));
  }
  j["sampler"] = sampler;
  j["timing_ms"] = timing_json(t);
  j["planner"] = {{"threads", planner.threads()}, {"isa", planner.isa()}, {"kernels", planner.kernel_path()}};
  j["trajectory"] = points_json(plan.ego);
  if (!plan.guidance.empty()) {
    // Each guidance of the plan in order: did it change the prediction, at how many evaluations.
    j["guidance"] = nlohmann::json::array();
    for (const GuidanceResult& g : plan.guidance)
      j["guidance"].push_back({{"name", g.name}, {"triggered", g.triggered}, {"calls", g.calls}});
  }
  if (c.arch == Arch::dp) {
    // Predicted neighbour i is the agent in slot i of neighbor_agents_past.
    j["neighbors"] = nlohmann::json::array();
    for (std::size_t n = 0; n < plan.neighbors.size(); ++n)
      j["neighbors"].push_back({{"agent_slot", n}, {"trajectory", points_json(plan.neighbors[n])}});
  }
  return j;
}

}  // namespace dfp::tools
