// The C++ API for embedders (C++17): load a model file once, plan every cycle.
//
//   auto model = dfp::Model::load("model.dfp");      // immutable, shareable
//   dfp::Planner planner(model);                      // per-run state: arena, caches, threads
//   dfp::Scene scene(model->config());                // storage for every key (docs/scene.md)
//   scene.set("lanes", data, count, shape, rank);     // each cycle, in place
//   planner.plan(scene, {}, plan);                    // into a Plan kept across cycles
//
// The C header over it is include/dfp/dfp.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <dfp/config.h>
#include <dfp/export.h>
#include <dfp/guidance.h>
#include <dfp/scene.h>

namespace dfp {

class Session;

// An immutable loaded model: a verified model file (dfp-export writes it) and
// its weights packed for the kernels. Opaque; share it between planners.
class DFP_EXPORT Model {
 public:
  // Maps and verifies `path`. A file that is not a model file (a checkpoint,
  // an args.json, a scene) is a dfp::Error saying to convert it with dfp-export.
  static std::shared_ptr<const Model> load(const std::string& path);
  // The same checks on a model file in memory (copied; `name` names it in errors).
  static std::shared_ptr<const Model> from_bytes(const void* data, std::size_t size, const std::string& name);
  ~Model();
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;

  // The sizes, normalisers and sampler defaults of the network (MODEL.md).
  const Config& config() const;
  // The model file's schema version and the tool that wrote it.
  std::uint32_t schema_version() const;
  const std::string& producer() const;
  // The linear layers' weight precision (docs/precision.md): "fp32", "bf16",
  // "fp16", or per part "encoder=bf16,decoder=fp32" (dfp-export --precision).
  const std::string& precision() const;
  // For a model with bf16 layers, the path their GEMMs were bound for at
  // load: "avx512bf16" (the CPU has AVX512-BF16 and the avx512 path was
  // active), "bfdot" (aarch64 with FEAT_BF16 and the neon path) or
  // "emulated"; "none" for a model without bf16 layers.
  const char* bf16_path() const;
  // For a model with fp16 layers: "fmlal" (aarch64 with FEAT_FHM and the
  // neon path) or "emulated"; "none" for a model without fp16 layers.
  const char* fp16_path() const;

 private:
  struct Impl;  // runtime/core/model_access.h
  explicit Model(std::unique_ptr<const Impl> impl);
  std::unique_ptr<const Impl> impl_;
  friend struct ModelAccess;
};

// Where the library's messages go. It writes nothing to stderr or stdout
// itself: without a handler (the default) a message is dropped. Today the
// only one is "no generated kernels for <signature> in this build; running
// the generic path" (info, once per signature). Errors are never logged:
// they are thrown as dfp::Error.
enum class LogLevel { info = 0, warning = 1 };
using LogHandler = void (*)(LogLevel level, const char* message, void* user);
// Thread-safe; nullptr removes the handler. `user` is passed back unchanged.
DFP_EXPORT void set_log_handler(LogHandler handler, void* user = nullptr);

// The library's version ("0.2.0") and the newest model-file schema version
// it reads (dfp-export of the same build writes it).
DFP_EXPORT const char* library_version();
DFP_EXPORT std::uint32_t supported_schema_version();

// Replaces the planner's own generator (MODEL.md section 5, "Noise tape").
// DFP: x_T [N_F, 4L] (unscaled), eps_u and eps_g [steps+1, N_H, 4L].
// DP: eps [P, F, 4] (unscaled). Flow Planner: x_T is its x_init [K, L, 4]
// (unscaled, FLOW_PLANNER.md 5).
struct NoiseTape {
  std::vector<float> x_T, eps_u, eps_g, eps;
};

// Intermediate tensors of one plan, for parity debugging (dfp-plan --dump)
// and the golden tests. Recording allocates; a plan without a trace does not.
struct Trace {
  std::vector<float> C;                 // [Nc, D]
  std::vector<std::uint8_t> token_invalid;  // [Nc], before mask[0] = false
  std::vector<float> r;                 // [D]
  std::vector<double> eval_t;           // [steps+1]
  // Per model call k (DFP: both branches when run; DP: the one branch).
  std::vector<std::vector<float>> u_X, u_t, u_out, g_X, g_t, g_out, state, x0_fused;
  // Flow Planner: C is the conditional scene's tokens [Nc, E], C_uncond the
  // unconditional's; the token distances of both [N, N]; per evaluation k
  // state[k] = x_t, g_* the conditional branch (flag 1), u_* the
  // unconditional (flag 0): t, x1 prediction (g_out, u_out), velocity;
  // x0_fused[k] the guided velocity; chunks the state at t = 1 [K, L, 4].
  std::vector<float> C_uncond, dist, dist_uncond, chunks;
  std::vector<std::uint8_t> token_invalid_uncond;
  std::vector<std::vector<float>> g_v, u_v;
  // The output of every block of the network, in the order they run: the
  // encoder's (DFP, DP: the agents', static objects' and lanes' token rows,
  // each fusion block, C after the norm, the route's r; Flow Planner: the
  // same three token rows, C and r), then the first denoiser call's (each DiT block's h and the final
  // layer's output over all rows of the call; Flow Planner: each MMDiT
  // block's three modalities of the conditional branch). dfp-accuracy's SQNR
  // per block (docs/precision.md).
  struct Block {
    std::string name;
    std::vector<float> out;
  };
  std::vector<Block> blocks;
};

// Wall time of each phase of one plan, in milliseconds (PlanOptions::profile):
// one field per line of include/dfp/phases.inc.
struct PhaseTimes {
  static constexpr int kMaxCalls = 1001;  // steps + 1 <= 1001
#define DFP_PLAN_PHASE(name, what) double name = 0;
#define DFP_CALL_PHASE(name, what) double name[kMaxCalls] = {};
#include <dfp/phases.inc>
  double total = 0;  // the whole plan
  int calls = 0;     // denoiser evaluations (each runs every active CFG branch in one batch)
};

struct PlanOptions {
  std::optional<float> cfg_weight;           // w; default from the model file
  std::optional<float> history_anneal_beta;  // beta
  std::optional<float> init_noise_std;       // sigma_init
  std::optional<int> steps;
  std::uint64_t seed = 0;
  const NoiseTape* noise = nullptr;  // instead of the seeded generator
  Trace* trace = nullptr;
  PhaseTimes* profile = nullptr;
  // Guidances of this plan, after the planner's (Planner::set_guidance), in
  // the order they run (include/dfp/guidance.h, docs/guidance.md); not owned.
  // At most kMaxGuidances in all.
  std::vector<Guidance*> guidance;
};

struct TrajectoryPoint {
  float t;        // seconds after the current step
  float x, y;     // metres, ego frame
  float cos_h, sin_h;
  float heading;  // atan2(sin, cos)
};

// What one guidance did in one plan.
struct GuidanceResult {
  std::string name;       // Guidance::name()
  bool triggered = false; // it changed the prediction at one evaluation or more
  int calls = 0;          // the evaluations at which it changed it
};

struct Plan {
  std::vector<TrajectoryPoint> ego;                     // F points
  std::vector<std::vector<TrajectoryPoint>> neighbors;  // DP: predicted neighbours (P - 1) x F
  std::vector<float> ego_norm;                          // F x 4, normalised units
  std::vector<GuidanceResult> guidance;                 // one per guidance of the plan, in order
};

// K candidate plans from one encoding (Planner::plan_candidates).
constexpr int kMaxCandidates = 64;
struct CandidateOptions {
  // Candidate i's noise: tapes[i] (an array of K tapes) when given, else the
  // seeded generator with seed PlanOptions::seed + i.
  const NoiseTape* tapes = nullptr;
  // Optional: the score of candidate i (higher is better), called once per
  // candidate after all are planned; the best is Candidates::chosen (the
  // first on ties). Without a scorer, chosen = 0.
  double (*score)(const Plan& plan, int index, void* user) = nullptr;
  void* user = nullptr;
};
struct Candidates {
  std::vector<Plan> plans;     // K: candidate i is the plan plan() gives with candidate i's noise, bit for bit
  std::vector<double> scores;  // K when scored, else empty
  int chosen = 0;
};

// Which kernels run the blocks: the generated, size-specialised ones when
// this build has them for the model's signature (automatic; otherwise the
// generic path, said once through the log handler), or one path forced (generated: an
// error when there are none).
enum class KernelPath { automatic, generic, generated };

struct PlannerOptions {
  int threads = 2;
  KernelPath kernels = KernelPath::automatic;
  // Threads and CPUs. Member 0 of the planner's team is the thread that
  // calls plan() (it runs its share of every op); members 1 .. threads - 1
  // are the planner's own threads. With `pin`, each of its own threads is
  // pinned to one CPU: cores[i] for member i, or, when `cores` is empty,
  // the i-th CPU this process may use (no pinning when it may use fewer
  // CPUs than `threads`). The calling thread keeps its affinity unless
  // `pin_caller` is set too: then the constructing thread is pinned to cores[0]
  // (or the first CPU) and gets its affinity back when the Planner is
  // destroyed on that thread (destroyed on another thread, it leaves the
  // constructing thread's affinity alone: that thread may be gone). Unpinned
  // planner threads may use every CPU the process started with.
  bool pin = true;
  bool pin_caller = false;
  std::vector<int> cores;  // empty, or one CPU per thread
  // How long (microseconds) a planner thread spins for the next op before it
  // sleeps in the kernel: long enough to bridge the gaps between the ops of
  // one plan, short enough that an idle planner costs no CPU between cycles
  // (bench/RESULTS.md, "Idle planner": the CPU time and the wake-up cost).
  // 0 .. 1000000.
  int spin_us = 50;
  // Largest `steps` a plan may ask for: the per-plan caches are sized for it
  // at construction (0 = max(20, the model's steps); at most 1000).
  int max_steps = 0;
  // The most candidates one plan_candidates call may ask for (1 ..
  // kMaxCandidates): DFP and DP decode all of them together, so the
  // denoiser's and the sampler's buffers are sized at construction for this
  // many (counted in max_buffer_bytes; Flow Planner's candidates run one
  // after another and need no more). Default 1: plan() alone.
  int max_candidates = 1;
  // Testing: recompute every cache (cross-attention K/V, time embeddings,
  // modulation vectors, preproj of shared tokens) in every denoiser call.
  // Gives the same bits as the cached path, slower.
  bool recompute = false;
  // The most the planner's buffers may take: every activation, cache and
  // scratch of a plan, made at construction in one arena. The constructor
  // computes them first and refuses a model that needs more, naming its
  // sizes, the total and the largest buffers, before allocating any. The
  // default, 512 MiB, is over 100 times what the default sizes need (2
  // threads: DFP 4.2 MB, DP 3.5 MB) and 3 times a DFP of 2000 one-step
  // chunks (178 MB); a DP of 1024 agents and neighbours over 4096 steps
  // needs 810 MiB. The C API plans with the default.
  std::size_t max_buffer_bytes = std::size_t(512) << 20;
  // A bf16 model (Model::precision()) whose weights were bound for the
  // emulated path (no AVX512-BF16 here) runs only when this is set or the
  // environment has DFP_BF16=emulate; otherwise the constructor throws
  // "planner: model is bf16 (...); this CPU has no AVX512-BF16; available:
  // ...". The emulated path gives the results of kernels::ref::linear_bf16's
  // rounding with the fp32 kernels, slower than avx512bf16.
  bool bf16_emulation = false;
  // The same for an fp16 model (no fp16 GEMM here: FEAT_FHM on aarch64 runs
  // it natively, x86 only emulated): set this or DFP_FP16=emulate, otherwise
  // the constructor throws "planner: model is fp16 (...); this CPU has no
  // FEAT_FHM (FMLAL); available: ...". The emulated path gives the bits of
  // kernels::ref::linear_f16's rounding with the fp32 kernels.
  bool fp16_emulation = false;
};

class DFP_EXPORT Planner {
 public:
  explicit Planner(std::shared_ptr<const Model> model, PlannerOptions options = {});
  ~Planner();
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  Plan plan(const Scene& scene, const PlanOptions& options = {});
  // Writes into `out`, reusing its storage.
  void plan(const Scene& scene, const PlanOptions& options, Plan& out);

  // plan() in two halves, as whisper.h separates encode from decode: encode()
  // validates and normalises the scene and caches C, r and the decoder's
  // cross-attention K/V; denoise() samples a trajectory from that cache and
  // may be called again with other options (w, beta, seed) without
  // re-encoding. `options.trace`/`profile` of encode() record the encoder part.
  void encode(const Scene& scene, const PlanOptions& options = {});
  void denoise(const PlanOptions& options, Plan& out);

  // K trajectories of one scene from one encoding (the encoder runs once):
  // candidate i samples with its own noise (CandidateOptions::tapes[i], or
  // seed options.seed + i) and is bit for bit the plan plan() gives with that
  // noise; the guidances apply to each. K is 1 .. PlannerOptions::max_candidates.
  // DFP and DP run the K candidates' denoiser evaluations together (every
  // candidate's CFG branches in one call of each block); Flow Planner runs
  // the candidates one after another. options.profile: the encoder phases
  // once; DFP/DP: each later phase and denoiser call k covers all the
  // candidates; Flow Planner: every other phase summed over the candidates
  // (denoiser call k: the sum of the candidates' call k); total the whole
  // call. options.noise and options.trace are not taken.
  // No allocation once `out` has held K plans of this planner.
  void plan_candidates(const Scene& scene, int K, const PlanOptions& options, Candidates& out,
                       const CandidateOptions& candidates = {});

  // Guidances run in every plan, ahead of PlanOptions::guidance (not owned;
  // an empty list removes them). At most kMaxGuidances; no null entry.
  void set_guidance(const std::vector<Guidance*>& guidance);

  const Model& model() const { return *model_; }
  int threads() const;
  // The largest `steps` a plan may ask for (PlannerOptions::max_steps).
  int max_steps() const;
  // The most candidates a plan_candidates call may ask for (PlannerOptions::max_candidates).
  int max_candidates() const;
  // The CPU each team member is pinned to, -1 for a member left unpinned
  // (member 0 unless pin_caller); empty when no thread is pinned.
  const std::vector<int>& cores() const;
  // "generated (<generator>)" or "generic".
  const char* kernel_path() const;
  // The instruction-set path the kernels run ("avx2", ...; DFP_ISA forces one).
  const char* isa() const;
  // Slices of parallel work team member `member` (0 = the calling thread)
  // has run since construction: shows that every thread took part.
  std::uint64_t slices_run(int member) const;

 private:
  std::shared_ptr<const Model> model_;
  std::unique_ptr<Session> session_;
};

}  // namespace dfp
