// A plan as JSON, the one document of dfp-plan --json and of each of
// dfp-batch's records: {"architecture", "signature", "seed", "units",
// "sampler", "timing_ms" (include/dfp/phases.inc's phases, a per-call one as
// "<name>_sum" and "<name>_calls", and "total"), "planner", "trajectory":
// [{"t", "x", "y", "heading"}, ...], DP: "neighbors": [{"agent_slot",
// "trajectory"}], and with guidance "guidance": [{"name", "triggered",
// "calls"}] (docs/guidance.md)}. Numbers are written in their shortest form that reads
// back as the same float.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <dfp/planner.h>

namespace dfp::tools {

// The shortest decimal that reads back as the same float ("0.1", not
// 0.100000001): for JSON as the double nearest to it (which nlohmann prints
// the same way), for CSV as text.
std::string shortest(float v);
double json_number(float v);

nlohmann::json points_json(const std::vector<TrajectoryPoint>& points);
// The phase times of one plan, in milliseconds to the nanosecond.
nlohmann::json timing_json(const PhaseTimes& t);
// The plan, what produced it (`noise`: "generator" or "tape <file>") and how long it took.
nlohmann::json plan_document(const Config& c, const Planner& planner, const PlanOptions& opt, const std::string& noise,
                             const Plan& plan, const PhaseTimes& t);

}  // namespace dfp::tools
