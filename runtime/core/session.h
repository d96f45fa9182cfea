// A planner session: what every architecture shares (the model and its bound
// weights, the arena, the thread team and its one-member teams, the kernel
// set, the scene's buffers and the sub-encoders, the shared ops, the
// guidance state, the plan's checks), and behind it one pipeline per family
// of models, the subclass that Session::create picks:
//
//   runtime/diffusion/pipeline.h  DiffusionPipeline: DFP and DP (the fusion
//                                 encoder, the DiT denoisers, DPM-Solver++)
//   runtime/flow/pipeline.h       FlowPipeline: Flow Planner (its context,
//                                 MMDiT decoder and ODE sampler)
//
// The planner calls plan(), encode()/denoise() and plan_candidates(); a
// pipeline implements normalise(), encode() and sample(). Each block runs
// through the session's kernel set (runtime/blocks/blocks.h: generated for
// the model's sizes and this CPU's ISA, or the generic one). Internal to the
// runtime (not installed).
//
//   runtime/core/session.cpp        construction, the shared ops, plan(), plan_candidates()
//   runtime/core/scene_encoder.cpp  the sub-encoders (agents, statics, lanes, route)
//   runtime/core/sampling.cpp       what every sampler shares: begin_encode, begin_denoise,
//                                   denoise()'s checks, running the guidances
//   runtime/core/guidance.cpp       the built-in guidances
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include "kernels/kernels.h"
#include "model/config.h"
#include "runtime/core/arena.h"
#include "runtime/core/scene_buffers.h"
#include "runtime/blocks/blocks.h"
#include <dfp/planner.h>
#include "runtime/core/schedule.h"
#include "runtime/core/team.h"
#include "runtime/core/weights.h"

namespace dfp {

class Session {
 public:
  // The pipeline of the model's architecture.
  static std::unique_ptr<Session> create(std::shared_ptr<const Model> model, const PlannerOptions& options,
                                         const std::vector<int>& cores);
  virtual ~Session();
  void plan(const Scene& scene, const PlanOptions& options, Plan& out);
  // The scene validated, normalised and encoded (the pipeline's encoder and
  // its per-plan caches); a failed encode leaves no encoded scene.
  virtual void encode(const Scene& scene, const PlanOptions& options) = 0;
  // The sampler on the encoded scene (sample()), the plan checked
  // (check_plan_output) and only then copied to `out`.
  void denoise(const PlanOptions& options, Plan& out);
  void plan_candidates(const Scene& scene, int K, const PlanOptions& options, const CandidateOptions& candidates,
                       Candidates& out);
  int threads() const { return team_.size(); }
  const std::vector<int>& cores() const { return team_.cores(); }
  const Team& team() const { return team_; }
  int max_steps() const { return max_steps_; }
  int max_candidates() const { return max_candidates_; }
  const char* kernel_path() const { return set_->generator; }
  const blocks::KernelSet& kernel_set() const { return *set_; }
  // Guidances of every plan (Planner::set_guidance), ahead of a plan's own.
  void set_guidance(const std::vector<Guidance*>& list);

 protected:
  // The shared state; the pipeline's constructor then reserves the scene's
  // buffers and its own in arena_ and calls commit_buffers().
  Session(std::shared_ptr<const Model> model, const PlannerOptions& options, const std::vector<int>& cores);
  // Every buffer reserved: refused above PlannerOptions::max_buffer_bytes
  // before anything is allocated, else allocated; b_ points at the scene's.
  // candidates: how many candidates the buffers hold, for the message.
  void commit_buffers(SceneBuffers& scene, std::size_t max_buffer_bytes, int candidates = 1);
  // The scene buffers' sizes that depend on the weights: the mixers' per
  // member scratch, the item MLPs' and the route MLP's hidden widths.
  std::vector<int> mixer_scratch() const;
  int item_hidden_width() const;
  int route_hidden_width() const;
  // The pipeline's parts: the scene's keys into b_ (normalised), and the
  // sampling loop into `out` (unchecked).
  virtual void normalise(const Scene& scene) = 0;
  virtual void sample(const PlanOptions& options, Plan& out) = 0;
  // `count` candidates sampled together into outs[0 .. count) (unchecked):
  // candidate i with tapes[i] when tapes is given, else seed options.seed +
  // i. False: the pipeline samples them one after another (plan_candidates
  // then calls sample() per candidate).
  virtual bool sample_candidates(const PlanOptions& options, int count, const NoiseTape* tapes, Plan* outs) {
    (void)options, (void)count, (void)tapes, (void)outs;
    return false;
  }

  // session.cpp: the ops outside the blocks, split over the team.
  void linear(int m, const float* x, int ldx, const rt::Lin& w, const kernels::Epilogue& e, float* y, int ldy,
              int n0, int n1, const kernels::RowNorm* norm = nullptr);
  // hidden: a buffer of at least m x the MLP's hidden width (checked: a
  // named error, never an overrun).
  void mlp(int m, const float* x, int ldx, const rt::Mlp& w, const Buf& hidden, const char* what, float* y, int ldy,
           const kernels::RowNorm* norm = nullptr);
  void layernorm(int m, const float* x, int ldx, const rt::Norm& w, float* y, int ldy);
  // The timestep embedder (both architectures' t_embedder MLP): `rows` rows
  // of kTimeFeatures sinusoidal features (session_util::time_features) ->
  // Linear + SiLU into hidden [rows][D] -> Linear into out [rows][D].
  void time_embedder(int rows, const float* features, float* hidden, float* out);
  // scene_encoder.cpp: DP's sub-encoders on the normalised scene (b_), which
  // every architecture runs (Flow Planner at its width E): the context
  // tokens, their positions and invalid flags, pos_emb on the valid ones,
  // the route condition r.
  void scene_tokens();
  void add_pos_emb();
  // The scene's keys every architecture reads (agents, statics, lanes and
  // their speed limits, the route) into b_, normalised when `apply`
  // (session_util::normalise_observation).
  void normalise_inputs(const Scene& scene, bool apply);
  void agents(float* tokens, float* pos);
  void statics(float* tokens, float* pos);
  void lanes(float* tokens, float* pos);
  void embed_items(const rt::MixerEncoder& w, int channels, int n, float* tokens);
  void route();
  // sampling.cpp: the start of encode: Trace::blocks set up from
  // options.trace, the scene validated and normalised (normalise()), the
  // normalise phase timed into options.profile; returns the clock from then.
  // Clears encoded_ (the pipeline sets it when the encoding is done).
  std::chrono::steady_clock::time_point begin_encode(const Scene& scene, const PlanOptions& options);
  // The start of sample (every architecture): an encoded scene, the plan's
  // steps within max_steps and its sampler parameters (PlanOptions, else the
  // model's), checked with its noise tape (runtime/core/input_checks.h: the
  // same named errors for every architecture).
  struct SamplerInputs {
    int steps = 0;
    float cfg_weight = 0, history_anneal_beta = 0, init_noise_std = 0;
  };
  SamplerInputs begin_denoise(const PlanOptions& options) const;
  // Guidance (sampling.cpp; the built-ins are runtime/core/guidance.cpp):
  // the raw ego state and route of the scene being encoded kept for the
  // guidances; a plan's list (the planner's, then the plan's) and its
  // results in out.guidance; one evaluation's guidances on the normalised
  // prediction in g_norm_ [F][4], the sum of their deltas (normalised) into
  // g_sum_; false when none changed it.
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
  SceneBuffers* b_ = nullptr;  // the pipeline's buffers' scene part (commit_buffers)
  const blocks::KernelSet* set_ = nullptr;
  // A bf16 model with one part fp32: the avx512bf16 set with that part's blocks
  // from the fp32 avx512 set (session.cpp, choose_avx512bf16_set).
  std::unique_ptr<blocks::KernelSet> mixed_set_;
  blocks::Dims dims_;
  blocks::MixerSizes agent_sizes_, lane_sizes_, route_sizes_;
  Plan staged_;  // sample's output before its checks (Session::denoise)
  bool encoded_ = false;
  bool recompute_ = false;  // PlannerOptions::recompute
  int max_steps_ = 0;
  int max_candidates_ = 1;  // PlannerOptions::max_candidates
  Schedule sched_;
  std::vector<Guidance*> planner_guidance_;
  Guidance* guidance_[kMaxGuidances] = {};
  int guidance_count_ = 0;
  std::vector<float> g_norm_, g_traj_, g_delta_, g_sum_, g_ego_, g_route_;
  bool g_has_ego_ = false;
  PlanOptions cand_opt_;   // a candidate's options (guidance reserved: assigning allocates nothing)
  PhaseTimes cand_prof_;   // a candidate's phases, summed into the caller's
  std::vector<Plan> staged_candidates_;  // plan_candidates' output before its checks (sized by the pipeline)
};

}  // namespace dfp
