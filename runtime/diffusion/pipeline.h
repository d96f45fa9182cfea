// The pipeline of the diffusion planners, DFP and DP (MODEL.md): the scene
// normalised (DFP: the ego history through the state normaliser; DP: the
// agents' current states), the fusion encoder into C and the route's r, the
// cross-attention K/V caches, then per plan the timestep conditions and
// modulation tables of the whole schedule, and DPM-Solver++ over the DiT
// denoiser (DFP's by-branch schedule on two threads).
//
//   runtime/diffusion/encoder.cpp   normalisation, the fusion encoder, C
//   runtime/diffusion/denoiser.cpp  conditions, modulation tables, the denoisers
//   runtime/diffusion/sampler.cpp   encode(), the sampling loop, noise, stitching, the output
#pragma once

#include <memory>

#include "runtime/core/session.h"
#include "runtime/diffusion/buffers.h"

namespace dfp {

class DiffusionPipeline final : public Session {
 public:
  DiffusionPipeline(std::shared_ptr<const Model> model, const PlannerOptions& options, const std::vector<int>& cores);
  void encode(const Scene& scene, const PlanOptions& options) override;

 private:
  using Buffers = DiffusionBuffers;
  void normalise(const Scene& scene) override;
  void sample(const PlanOptions& options, Plan& out) override;
  bool sample_candidates(const PlanOptions& options, int count, const NoiseTape* tapes, Plan* outs) override;
  // sampler.cpp: DPM-Solver++ over `count` candidates decoded together (1
  // for plan(); at most batch_): candidate i samples with tapes[i] when
  // tapes is given, else with options.noise (count 1) or seed
  // options.seed + i, into outs[i].
  void sample_batch(const PlanOptions& options, int count, const NoiseTape* tapes, Plan* outs);
  // encoder.cpp
  void run_encoder();
  void fusion();
  // denoiser.cpp
  void cross_kv(std::size_t block);
  void condition(int rows, const double* t);
  void modulation_tables(int rows);
  int ada_width() const;
  float* block_table(std::size_t block);
  blocks::DitCall dit_call(std::size_t block, int r0, int branches, int tokens, const int* rowt,
                           const std::uint8_t* key_mask, Team& team, int member);
  void copy_gates(std::size_t block, int r0, int rows, const int* rowt);
  void blocks_on_rows(int r0, int rows, const int* rowt, float* out, Team& team, int member);
  bool by_group(int groups) const;
  void denoise_dfp(int count, int branches, const float* x, const int* rowt, float* out);
  void denoise_dp(int count, const float* x, int tidx, float* out);

  std::unique_ptr<Buffers> d_;
  int table_rows_ = 0;      // rows of the modulation tables
  int group_split_ = -1;    // DFP_GROUP_SPLIT (by_group): -1 automatic, 0 off, 1 on
  int batch_ = 1;           // candidates the denoiser buffers hold (max_candidates_)
};

}  // namespace dfp
