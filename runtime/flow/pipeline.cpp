// FlowPipeline's construction: the shared state (Session), then the scene's
// buffers and Flow Planner's own in the arena, sized for the worst case and
// refused above PlannerOptions::max_buffer_bytes before anything is
// allocated.
#include "runtime/flow/pipeline.h"

#include <cstdlib>
#include <string>

#include <dfp/error.h>

namespace dfp {

FlowPipeline::FlowPipeline(std::shared_ptr<const Model> model, const PlannerOptions& options,
                           const std::vector<int>& cores)
    : Session(std::move(model), options, cores), scene_(std::make_unique<SceneBuffers>()),
      f_(std::make_unique<FlowBuffers>()) {
  if (const char* env = std::getenv("DFP_FP_SCHEDULE")) {
    const std::string v = env;
    if (v == "columns") schedule_ = BranchSchedule::columns;
    else if (v == "tail") schedule_ = BranchSchedule::tail;
    else if (v == "branch") schedule_ = BranchSchedule::branch;
    else throw Error("planner: DFP_FP_SCHEDULE '" + v + "': expected columns, tail or branch");
  }
  scene_->reserve_scene(arena_, c_, team_.size(), mixer_scratch(), item_hidden_width(), route_hidden_width());
  f_->reserve(arena_, c_, team_.size(), max_steps_);
  commit_buffers(*scene_, options.max_buffer_bytes);
  scene_->point_scene();
  f_->point();
  guided_x1_.assign(std::size_t(c_.fp_chunks()) * std::size_t(c_.token_dim()), 0.0f);
}

}  // namespace dfp
