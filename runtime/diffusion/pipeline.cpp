// DiffusionPipeline's construction: the shared state (Session), then the
// scene's buffers and DFP's or DP's own in the arena, sized for the worst
// case and refused above PlannerOptions::max_buffer_bytes before anything
// is allocated.
#include <algorithm>
#include <cstdlib>

#include "runtime/diffusion/pipeline.h"

namespace dfp {

DiffusionPipeline::DiffusionPipeline(std::shared_ptr<const Model> model, const PlannerOptions& options,
                                     const std::vector<int>& cores)
    : Session(std::move(model), options, cores), d_(std::make_unique<Buffers>()) {
  const Config& c = c_;
  // Every time of a plan's schedule (DFP: 1, 0, and t_k, t_k^beta per call).
  const int M = c.arch == Arch::dfp ? 2 * c.dfp_tokens() : c.dp_agents();
  table_rows_ = std::max(M, c.arch == Arch::dfp ? 2 * (max_steps_ + 1) + 2 : max_steps_ + 1);
  batch_ = max_candidates_;
  if (const char* e = std::getenv("DFP_GROUP_SPLIT")) group_split_ = std::atoi(e) != 0;
  d_->reserve(arena_, c, team_.size(), batch_, table_rows_, ada_width(), mixer_scratch(), item_hidden_width(),
              route_hidden_width());
  commit_buffers(*d_, options.max_buffer_bytes, batch_);
  d_->point();
  staged_candidates_.resize(std::size_t(batch_));  // never shrunk: their storage stays
}

}  // namespace dfp
