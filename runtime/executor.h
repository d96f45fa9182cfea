// The executor: a planner session runs the model's blocks in graph order
// (encoder, route encoder, then the denoiser per sampler step), each block
// through the session's kernel set (runtime/blocks/blocks.h: generated for
// the model's sizes and this CPU's ISA, or the generic one). Internal to the
// runtime (not installed).
//
//   runtime/session.cpp   construction: the arena, the kernel set, small ops
//   runtime/encoder.cpp   normalisation, the encoder, the route encoder
//   runtime/denoiser.cpp  time embeddings, modulation tables, the denoisers
//   runtime/sampler.cpp   the sampling loop, noise, stitching, the output
//   runtime/fp_*.cpp      Flow Planner (FLOW_PLANNER.md): its encoder, its
//                         decoder and per-plan tables, its ODE sampler
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include "kernels/kernels.h"
#include "model/config.h"
#include "runtime/arena.h"
#include "runtime/blocks/blocks.h"
#include <dfp/planner.h>
#include "runtime/schedule.h"
#include "runtime/team.h"
#include "runtime/weights.h"

namespace dfp {

class Session {
 public:
  Session(std::shared_ptr<const Model> model, const PlannerOptions& options, const std::vector<int>& cores);
  ~Session();
  void plan(const Scene& scene, const PlanOptions& options, Plan& out);
  void encode(const Scene& scene, const PlanOptions& options);
  void denoise(const PlanOptions& options, Plan& out);
  void plan_candidates(const Scene& scene, int K, const PlanOptions& options, const CandidateOptions& candidates,
                       Candidates& out);
  int threads() const { return team_.size(); }
  const std::vector<int>& cores() const { return team_.cores(); }
  const Team& team() const { return team_; }
  int max_steps() const { return max_steps_; }
  const char* kernel_path() const { return set_->generator; }
  const blocks::KernelSet& kernel_set() const { return *set_; }
  // Guidances of every plan (Planner::set_guidance), ahead of a plan's own.
  void set_guidance(const std::vector<Guidance*>& list);

 private:
  struct Buffers;
  struct FpBuffers;  // runtime/fp_buffers.h
  // session.cpp: the ops outside the blocks, split over the team.
  void linear(int m, const float* x, int ldx, const rt::Lin& w, const kernels::Epilogue& e, float* y, int ldy,
              int n0, int n1, const kernels::RowNorm* norm = nullptr);
  // hidden: a buffer of at least m x the MLP's hidden width (checked: a
  // named error, never an overrun).
  void mlp(int m, const float* x, int ldx, const rt::Mlp& w, const Buf& hidden, const char* what, float* y, int ldy,
           const kernels::RowNorm* norm = nullptr);
  void layernorm(int m, const float* x, int ldx, const rt::Norm& w, float* y, int ldy);
  // encoder.cpp
  void normalise(const Scene& scene);
  void scene_tokens();
  void add_pos_emb();
  void run_encoder();
  void agents(float* tokens, float* pos);
  void statics(float* tokens, float* pos);
  void lanes(float* tokens, float* pos);
  void embed_items(const rt::MixerEncoder& w, int channels, int n, float* tokens);
  void fusion();
  void route();
  // sampler.cpp: the start of encode (either architecture): the scene
  // validated and normalised (fp_normalise for Flow Planner), the normalise
  // phase timed; returns the clock from then. Clears encoded_ (the caller
  // sets it when the encoding is done).
  std::chrono::steady_clock::time_point begin_encode(const Scene& scene, PhaseTimes* profile);
  // sampler.cpp: the start of denoise (either architecture): an encoded
  // scene, the plan's steps within max_steps and its sampler parameters
  // (PlanOptions, else the model's), checked with its noise tape
  // (runtime/input_checks.h: the same named errors for every architecture).
  struct SamplerInputs {
    int steps = 0;
    float cfg_weight = 0, history_anneal_beta = 0, init_noise_std = 0;
  };
  SamplerInputs begin_denoise(const PlanOptions& options) const;
  // sampler.cpp: DFP's and DP's DPM-Solver++ loop; denoise() runs it (or
  // fp_denoise) and then checks the plan (check_plan_output).
  void diffusion_denoise(const PlanOptions& options, Plan& out);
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
  bool by_branch(int branches) const;
  void denoise_dfp(int branches, const float* x, const int* rowt, float* out);
  void denoise_dp(const float* x, int tidx, float* out);
  // Flow Planner: fp_encoder.cpp, fp_denoiser.cpp, fp_sampler.cpp.
  void fp_normalise(const Scene& scene);
  void fp_context(int branch, int drop0, int drops);
  void fp_encode(const Scene& scene, const PlanOptions& options);
  void fp_tables(int e0, int n);
  void fp_eval(const int* branches, int nb, int e, const float* x);
  void fp_denoise(const PlanOptions& options, Plan& out);
  // guidance (sampler.cpp; the built-ins are runtime/guidance.cpp): the raw
  // ego state and route of the scene being encoded kept for the guidances;
  // a plan's list (the planner's, then the plan's) and its results in
  // out.guidance; one evaluation's guidances on the normalised prediction in
  // g_norm_ [F][4], the sum of their deltas (normalised) into g_sum_;
  // false when none changed it.
  // Trace::blocks: set by encode() from PlanOptions::trace, cleared after the
  // first denoiser call; trace_block() appends one block's output.
  void trace_block(const std::string& name, const float* x, std::size_t n);
  Trace* block_trace_ = nullptr;
  void keep_guidance_scene(const Scene& scene);
  void begin_guidance(const PlanOptions& options, Plan& out);
  bool run_guidance(int call, int calls, double t, double noise_level, Plan& out);

  std::shared_ptr<const Model> model_;
  const Config& c_;
  const BoundWeights& w_;
  Team team_;
  // One one-member team per member of team_ (no threads): the team a member
  // passes to the blocks when it runs a whole CFG branch alone.
  std::vector<std::unique_ptr<Team>> solo_;
  Arena arena_;
  std::unique_ptr<Buffers> b_;
  std::unique_ptr<FpBuffers> fp_;  // Flow Planner only
  const blocks::KernelSet* set_ = nullptr;
  // A bf16 model with one part fp32: the avx512bf16 set with that part's blocks
  // from the fp32 avx512 set (session.cpp, choose_bf16_set).
  std::unique_ptr<blocks::KernelSet> mixed_set_;
  blocks::Dims dims_;
  blocks::MixerSizes agent_sizes_, lane_sizes_, route_sizes_;
  Plan staged_;  // denoise's output before its checks (Session::denoise)
  bool encoded_ = false;
  bool recompute_ = false;  // PlannerOptions::recompute
  int max_steps_ = 0;
  int table_rows_ = 0;      // rows of the modulation tables
  Schedule sched_;
  std::vector<Guidance*> planner_guidance_;
  Guidance* guidance_[kMaxGuidances] = {};
  int guidance_count_ = 0;
  std::vector<float> g_norm_, g_traj_, g_delta_, g_sum_, g_chunks_, g_ego_, g_route_;
  bool g_has_ego_ = false;
  PlanOptions cand_opt_;   // a candidate's options (guidance reserved: assigning allocates nothing)
  PhaseTimes cand_prof_;   // a candidate's phases, summed into the caller's
};

}  // namespace dfp
