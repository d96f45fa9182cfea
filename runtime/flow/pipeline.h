// The pipeline of Flow Planner (FLOW_PLANNER.md): the scene normalised (or
// raw, for checkpoints before upstream 5e8a46e), DP's sub-encoders at width E
// into the context of each CFG branch, the token distances, then per plan
// the conditions and modulation tables of every evaluation time and the ODE
// sampler over the MMDiT decoder, both branches per evaluation.
//
//   runtime/flow/encoder.cpp  normalisation, the branches' contexts, encode()
//   runtime/flow/decoder.cpp  the per-plan tables, one evaluation
//   runtime/flow/sampler.cpp  the ODE sampler, chunk assembly, the output
#pragma once

#include <memory>
#include <vector>

#include "runtime/core/session.h"
#include "runtime/flow/buffers.h"

namespace dfp {

class FlowPipeline final : public Session {
 public:
  FlowPipeline(std::shared_ptr<const Model> model, const PlannerOptions& options, const std::vector<int>& cores);
  void encode(const Scene& scene, const PlanOptions& options) override;

 private:
  void normalise(const Scene& scene) override;
  void sample(const PlanOptions& options, Plan& out) override;
  void branch_context(int branch, int drop0, int drops);
  void plan_tables(int e0, int n);
  void evaluate(const int* branches, int nb, int e, const float* x);

  std::unique_ptr<SceneBuffers> scene_;
  std::unique_ptr<FlowBuffers> f_;
  std::vector<float> guided_x1_;  // the CFG-fused x1 chunks the guidances see (sampler.cpp)
  // The 2-thread schedule of an evaluation with both CFG branches (evaluate()):
  // every step on the whole team (columns), a branch per member for the
  // tail and final layer (tail) or for the whole evaluation (branch, the
  // default: the fastest in bench/RESULTS.md, "Flow Planner efficiency").
  // All give the same bits. DFP_FP_SCHEDULE overrides it (for benchmarks).
  enum class BranchSchedule { columns, tail, branch };
  BranchSchedule schedule_ = BranchSchedule::branch;
};

}  // namespace dfp
