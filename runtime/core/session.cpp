// A planner session: its kernel set, its arena (every buffer of a plan,
// sized at construction for the worst case) and the ops that run outside
// the blocks.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>

#include <dfp/error.h>
#include "kernels/isa.h"
#include "runtime/core/session.h"
#include "runtime/diffusion/pipeline.h"
#include "runtime/flow/pipeline.h"
#include "runtime/core/input_checks.h"
#include "runtime/core/kernel_registry.h"
#include "runtime/core/log.h"
#include "runtime/core/model_access.h"
#include "runtime/core/weights.h"

namespace dfp {

namespace {

// Slices per team member of the encoder's tall GEMMs: a preempted member's
// rows move over to the other.
constexpr int kSlicesPerMember = 4;

// The kernel set for this model and the active ISA path.
const blocks::KernelSet* choose_set(const Config& c, KernelPath path) {
  if (path == KernelPath::generic) return &blocks::generic_set();
  const char* isa = kernels::isa_name(kernels::active_isa());
  if (const blocks::KernelSet* s = gen::find(c.signature(), isa)) return s;
  if (path == KernelPath::generated)
    throw Error("planner: no generated kernels for " + c.signature() + " on the " + isa +
                " path in this build (rebuild with -DDFP_KERNEL_MODELS=<model.dfp>; docs/codegen.md)");
  // Said once per signature and path per process.
  static std::mutex mu;
  static std::vector<std::string> told;
  const std::string key = c.signature() + " " + isa;
  std::lock_guard<std::mutex> lock(mu);
  if (std::find(told.begin(), told.end(), key) == told.end()) {
    told.push_back(key);
    log_message(LogLevel::info, "no generated kernels for " + c.signature() + " on the " + isa +
                                    " path in this build; running the generic path");
  }
  return &blocks::generic_set();
}

// choose_bf16_set's avx512bf16 case: the generated avx512bf16 set of the
// model's signature; with one part fp32, that part's blocks from the fp32
// avx512 set (into *mixed); else the generic set.
const blocks::KernelSet* choose_avx512bf16_set(const Model& m, const BoundWeights& w, const PlannerOptions& options,
                                               std::unique_ptr<blocks::KernelSet>& mixed) {
  if (options.kernels == KernelPath::generic) return &blocks::generic_set();
  const std::string sig = m.config().signature();
  const blocks::KernelSet* s = gen::find(sig, "avx512bf16");
  if (!s) {
    if (options.kernels == KernelPath::generated)
      throw Error("planner: model is bf16 (" + m.precision() + "): no generated avx512bf16 kernels for " + sig +
                  " in this build (rebuild with -DDFP_KERNEL_MODELS=<model.dfp> and DFP_KERNEL_BF16 on; docs/codegen.md)");
    static std::once_flag told;
    std::call_once(told, [&] {
      log_message(LogLevel::info, "no generated avx512bf16 kernels for " + sig + " in this build; running the generic path");
    });
    return &blocks::generic_set();
  }
  const blocks::KernelSet* f = w.precision.encoder == w.precision.decoder ? nullptr : gen::find(sig, "avx512");
  if (!f) return s;  // all bf16, or no fp32 set: the fp32 part runs kernels::linear inside s
  mixed = std::make_unique<blocks::KernelSet>(*s);
  if (w.precision.encoder == WeightType::f32) {
    mixed->agents = f->agents, mixed->lanes = f->lanes, mixed->route = f->route, mixed->fusion_block = f->fusion_block;
  } else {
    mixed->dit_block = f->dit_block, mixed->final_layer = f->final_layer, mixed->preproj = f->preproj;
    mixed->mmdit_block = f->mmdit_block, mixed->fp_tail = f->fp_tail;
  }
  return mixed.get();
}

// A model with bf16 or fp16 linear layers (docs/precision.md), on the paths
// its weights were bound for: bf16 on avx512bf16 above; otherwise the
// generic set. An emulated path runs only when the caller asked for it.
const blocks::KernelSet* choose_reduced_set(const Model& m, const BoundWeights& w, const PlannerOptions& options,
                                            std::unique_ptr<blocks::KernelSet>& mixed) {
  if (w.precision.any_bf16() && w.bf16_path == kernels::Bf16Path::avx512bf16)
    return choose_avx512bf16_set(m, w, options, mixed);
  const std::string type = w.precision.any_bf16() ? "bf16" : "fp16";
  const std::string what = "planner: model is " + type + " (" + m.precision() + ")";
  if (options.kernels == KernelPath::generated)
    throw Error(what + (w.precision.any_bf16()
                            ? ": its weights are bound for the emulated bf16 path, which runs the generic kernel set only "
                              "(the generated bf16 sets are avx512bf16); use KernelPath::generic or automatic"
                            : ": the generated kernel sets are fp32 and avx512bf16 only; use KernelPath::generic or "
                              "automatic"));
  std::string available;
  for (int i = 0; i < kernels::kIsaCount; ++i)
    if (kernels::isa_supported(kernels::Isa(i)))
      available += std::string(available.empty() ? "" : ", ") + kernels::isa_name(kernels::Isa(i));
  const char* isa = kernels::isa_name(kernels::active_isa());
  // Refuses an emulated path not asked for: `why` it is emulated.
  auto refuse = [&](const std::string& t, const std::string& why, const char* option, const char* env) {
    throw Error("planner: model is " + t + " (" + m.precision() + "); " + why + "; available: " + available +
                " (fp32) and the emulated " + t + " fallback, which runs only when asked for: PlannerOptions::" +
                option + ", dfp_planner_params." + option + " or " + env + "=emulate");
  };
  auto asked = [](bool option, const char* env) {
    const char* v = std::getenv(env);
    return option || (v && std::string(v) == "emulate");
  };
  if (w.precision.any_bf16() && w.bf16_path == kernels::Bf16Path::emulated &&
      !asked(options.bf16_emulation, "DFP_BF16")) {
#if DFP_ISA_AARCH64
    const bool has = kernels::cpu_has_arm_bf16(), on_path = kernels::active_isa() == kernels::Isa::neon;
    const std::string feature = "FEAT_BF16", missing = "this CPU has no FEAT_BF16 (BFDOT)";
#else
    const bool has = kernels::cpu_has_avx512bf16(), on_path = kernels::active_isa() == kernels::Isa::avx512;
    const std::string feature = "AVX512-BF16", missing = "this CPU has no AVX512-BF16";
#endif
    refuse("bf16",
           !has       ? missing
           : !on_path ? "this CPU has " + feature + " but the model was loaded on the " + isa + " path (DFP_ISA, force_isa)"
                      : "this CPU has " + feature + " but the model was bound for the emulated path (force_bf16_path)",
           "bf16_emulation", "DFP_BF16");
  }
  if (w.precision.any_f16() && w.f16_path == kernels::F16Path::emulated &&
      !asked(options.fp16_emulation, "DFP_FP16")) {
#if DFP_ISA_AARCH64
    refuse("fp16",
           !kernels::cpu_has_fhm() ? std::string("this CPU has no FEAT_FHM (FMLAL)")
           : kernels::active_isa() != kernels::Isa::neon
               ? std::string("this CPU has FEAT_FHM but the model was loaded on the ") + isa + " path (DFP_ISA, force_isa)"
               : std::string("this CPU has FEAT_FHM but the model was bound for the emulated path (force_f16_path)"),
           "fp16_emulation", "DFP_FP16");
#else
    refuse("fp16", "this build has no fp16 GEMM for this CPU (fp16 runs natively on aarch64 with FEAT_FHM)",
           "fp16_emulation", "DFP_FP16");
#endif
  }
  static std::once_flag told;
  std::call_once(told, [&] {
    log_message(LogLevel::info, "a " + type + " model runs the generic kernel set here (generated reduced-precision sets: avx512bf16 only)");
  });
  return &blocks::generic_set();
}

blocks::MixerSizes mixer_sizes(int steps, int features, int tokens, int channels) {
  blocks::MixerSizes s;
  s.steps = steps, s.features = features, s.tokens = tokens, s.channels = channels;
  return s;
}

// The sizes a planner's buffers grow with, for its messages.
std::string buffer_sizes(const Config& c) {
  auto s = [](const char* name, int v) { return std::string(name) + " " + std::to_string(v); };
  std::string out = s("hidden_dim", c.hidden_dim) + ", " + s("agent_num", c.agent_num) + " x " +
                    s("time_len", c.time_len) + ", " + s("static_objects_num", c.static_objects_num) + ", " +
                    s("lane_num", c.lane_num) + " x " + s("lane_len", c.lane_len) + ", " +
                    s("route_num", c.route_num) + " x " + s("route_len", c.route_len) + ", " +
                    s("future_len", c.future_len);
  if (c.arch == Arch::dp) out += ", " + s("predicted_neighbor_num", c.predicted_neighbor_num);
  if (c.arch == Arch::dfp)
    out += ", " + s("history_len", c.history_len) + ", " + s("chunk_len", c.chunk_len) + ", " +
           s("chunk_stride", c.chunk_stride);
  return out;
}

}  // namespace

std::unique_ptr<Session> Session::create(std::shared_ptr<const Model> model, const PlannerOptions& options,
                                         const std::vector<int>& cores) {
  if (model->config().arch == Arch::fp) return std::make_unique<FlowPipeline>(std::move(model), options, cores);
  return std::make_unique<DiffusionPipeline>(std::move(model), options, cores);
}

Session::Session(std::shared_ptr<const Model> model, const PlannerOptions& options, const std::vector<int>& cores)
    : model_(std::move(model)), c_(model_->config()), w_(model_weights(*model_)),
      team_(options.threads, cores, options.spin_us) {
  recompute_ = options.recompute;
  set_ = w_.precision.any_reduced() ? choose_reduced_set(*model_, w_, options, mixed_set_) : choose_set(c_, options.kernels);
  max_steps_ = options.max_steps > 0 ? options.max_steps : std::max(20, c_.sampler.steps);
  if (max_steps_ > PhaseTimes::kMaxCalls - 1)
    throw Error("planner: max_steps = " + std::to_string(max_steps_) + ", expected 1 .. " +
                std::to_string(PhaseTimes::kMaxCalls - 1));
  max_candidates_ = options.max_candidates;
  const Config& c = c_;
  dims_ = blocks::dims_of(c);
  agent_sizes_ = mixer_sizes(c.time_len, 9, agent_mixer(c).tokens, agent_mixer(c).channels);
  lane_sizes_ = mixer_sizes(c.lane_len, 8, lane_mixer(c).tokens, lane_mixer(c).channels);
  route_sizes_ = mixer_sizes(c.route_num * c.route_len, 4, route_mixer(c).tokens, route_mixer(c).channels);
  for (int i = 0; i < team_.size(); ++i) solo_.push_back(std::make_unique<Team>(1, std::vector<int>{}));
  sched_.reset(c.sampler.t_max, c.sampler.t_0, max_steps_);  // sized once for the largest grid
  // The guidances' buffers (sampling.cpp): the prediction [F][4] normalised,
  // de-normalised, one delta and their sum; the scene's raw ego state and
  // route.
  const std::size_t F4 = std::size_t(c.future_len) * 4;
  for (std::vector<float>* v : {&g_norm_, &g_traj_, &g_delta_, &g_sum_}) v->assign(F4, 0.0f);
  g_ego_.assign(kEgoFeatures, 0.0f);
  g_route_.assign(std::size_t(c.route_num) * std::size_t(c.route_len) * kLaneFeatures, 0.0f);
  planner_guidance_.reserve(kMaxGuidances);
  cand_opt_.guidance.reserve(kMaxGuidances);
}

std::vector<int> Session::mixer_scratch() const {
  return {agent_sizes_.scratch(), lane_sizes_.scratch(), route_sizes_.scratch()};
}

int Session::item_hidden_width() const {
  // The item MLPs' hidden buffers from the ops themselves, the bound weights
  // (the executor before 7b24e38 gave every encoder MLP one hidden buffer
  // sized from another dimension: "internal: mlp hidden buffer too small"
  // on every plan of a DFP of 2000 one-step chunks, issues 11, 12 and 24).
  return std::max({w_.agents.emb_project.fc1.p.n, w_.lanes.emb_project.fc1.p.n, w_.statics.fc1.p.n, 1});
}

int Session::route_hidden_width() const { return std::max(w_.route.emb_project.fc1.p.n, 1); }

void Session::commit_buffers(SceneBuffers& scene, std::size_t max_buffer_bytes, int candidates) {
  const Config& c = c_;
  // Every buffer's size is known now: a model whose buffers exceed the
  // limit is refused before any of them is allocated (a DP model of 1024
  // agents and neighbours touched 2.26 GiB before failing).
  const std::string owner = "planner: " + std::string(arch_name(c.arch)) + " model " + c.signature() + " (" +
                            buffer_sizes(c) + "; " + std::to_string(team_.size()) + " threads, max_steps " +
                            std::to_string(max_steps_) +
                            (candidates > 1 ? ", max_candidates " + std::to_string(candidates) : std::string()) + ")";
  const std::size_t need = arena_.planned_bytes(owner);
  if (need > max_buffer_bytes) {
    char gib[32];
    if (need >= (std::size_t(1) << 30))
      std::snprintf(gib, sizeof gib, "%.2f GiB", double(need) / double(std::size_t(1) << 30));
    else
      std::snprintf(gib, sizeof gib, "%.1f MiB", double(need) / double(std::size_t(1) << 20));
    throw Error(owner + " needs " + gib + " of buffers (" + std::to_string(need) + " bytes; the largest: " +
                arena_.largest(3) + "): more than the limit of " + std::to_string(max_buffer_bytes) +
                " bytes (PlannerOptions::max_buffer_bytes)");
  }
  arena_.commit(owner);
  b_ = &scene;
}

Session::~Session() = default;

// Tall (encoder): each member streams its rows against all the weights, in
// whole 12-row register tiles, four slices per member. Short (decoder):
// each member reads a share of the weights, by output columns.
void Session::linear(int m, const float* x, int ldx, const rt::Lin& w, const kernels::Epilogue& e, float* y, int ldy,
                     int n0, int n1, const kernels::RowNorm* norm) {
  if (m <= 0 || n1 <= n0) return;
  const long work = long(m) * (n1 - n0) * w.p.k;
  kernels::LinearArgs a = blocks::linear_args(m, x, ldx, norm, w, y, ldy);
  a.e = e;
  if (m >= 32 * team_.size()) {
    team_.split(
        m, 12, work,
        [&](int b, int en, int) {
          kernels::LinearArgs s = a;
          s.m = en - b;
          s.x = x + std::size_t(b) * ldx;
          s.y = y + std::size_t(b) * ldy;
          if (s.e.gate) s.e.gate += std::size_t(b) * e.ldg;
          if (s.e.row_bias) s.e.row_bias += b;
          kernels::RowNorm shifted;
          if (norm && norm->rowt) {
            shifted = *norm;
            shifted.rowt += b;
            s.norm = &shifted;
          }
          s.n0 = n0;
          s.n1 = n1;
          kernels::linear(s);
        },
        kSlicesPerMember);
  } else {
    a.m = m;
    team_.split(n1 - n0, kernels::kPackAlign, work, [&](int b, int en, int) {
      kernels::LinearArgs s = a;
      s.n0 = n0 + b;
      s.n1 = n0 + en;
      kernels::linear(s);
    });
  }
}

void Session::mlp(int m, const float* x, int ldx, const rt::Mlp& w, const Buf& hidden_buf, const char* what, float* y,
                  int ldy, const kernels::RowNorm* norm) {
  const std::size_t need = std::size_t(std::max(m, 0)) * std::size_t(w.fc1.p.n);
  if (need > hidden_buf.size())
    throw Error(std::string("planner: internal: the ") + what + " needs " + std::to_string(m) + " x " +
                std::to_string(w.fc1.p.n) + " = " + std::to_string(need) + " floats of hidden buffer, it holds " +
                std::to_string(hidden_buf.size()) + " (a buffer sized from the wrong dimension; report it with " +
                c_.signature() + ")");
  float* hidden = hidden_buf.data();
  kernels::Epilogue e1;
  e1.act = w.act;
  linear(m, x, ldx, w.fc1, e1, hidden, w.fc1.p.n, 0, w.fc1.p.n, norm);
  linear(m, hidden, w.fc1.p.n, w.fc2, kernels::Epilogue{}, y, ldy, 0, w.fc2.p.n);
}

void Session::time_embedder(int rows, const float* features, float* hidden, float* out) {
  const int D = c_.hidden_dim;
  kernels::Epilogue silu;
  silu.act = kernels::Act::silu;
  linear(rows, features, kTimeFeatures, w_.t_mlp0, silu, hidden, D, 0, D);
  linear(rows, hidden, D, w_.t_mlp2, kernels::Epilogue{}, out, D, 0, D);
}

void Session::layernorm(int m, const float* x, int ldx, const rt::Norm& w, float* y, int ldy) {
  if (m <= 0) return;
  team_.split(m, 1, long(m) * w.n * 4, [&](int b, int e, int) {
    kernels::layernorm(e - b, w.n, x + std::size_t(b) * ldx, ldx, w.w, w.b, 1e-5f, nullptr, nullptr, 0,
                       y + std::size_t(b) * ldy, ldy);
  });
}

void Session::plan_candidates(const Scene& scene, int K, const PlanOptions& opt, const CandidateOptions& co,
                              Candidates& out) {
  const auto t0 = std::chrono::steady_clock::now();
  if (K < 1 || K > max_candidates_)
    throw Error("plan_candidates: K = " + std::to_string(K) + ", expected 1 .. " + std::to_string(max_candidates_) +
                " (PlannerOptions::max_candidates)");
  if (opt.noise)
    throw Error("plan_candidates: PlanOptions::noise is not taken: give CandidateOptions::tapes, one per candidate");
  if (opt.trace) throw Error("plan_candidates: PlanOptions::trace is not taken (trace a single plan)");
  if (opt.guidance.size() > std::size_t(kMaxGuidances))
    throw Error("plan: " + std::to_string(opt.guidance.size()) + " guidances of the plan, expected at most " +
                std::to_string(kMaxGuidances));
  const int steps = opt.steps.value_or(c_.sampler.steps);
  if (co.tapes && steps >= 1 && steps <= max_steps_)  // else denoise names the steps
    for (int i = 0; i < K; ++i) {
      try {
        check_noise_tape(c_, steps, co.tapes[i]);
      } catch (const Error& e) {
        throw Error("plan_candidates: CandidateOptions::tapes[" + std::to_string(i) + "]: " + e.what());
      }
    }
  encode(scene, opt);  // once; its phases into opt.profile
  out.plans.resize(std::size_t(K));
  if (sample_candidates(opt, K, co.tapes, staged_candidates_.data())) {
    // The pipeline sampled the K candidates together (DFP and DP: their
    // denoiser evaluations in one batch) into the staged plans, copied out
    // once every one passed its checks.
    for (int i = 0; i < K; ++i) check_plan_output(staged_candidates_[std::size_t(i)]);
    for (int i = 0; i < K; ++i) {
      const Plan& s = staged_candidates_[std::size_t(i)];
      Plan& p = out.plans[std::size_t(i)];
      p.ego = s.ego, p.neighbors = s.neighbors, p.ego_norm = s.ego_norm, p.guidance = s.guidance;
    }
  } else {
    // One candidate after another (Flow Planner, DFP and DP in the recompute mode).
    cand_opt_ = opt;  // the guidance list's storage is reserved: no allocation
    cand_opt_.profile = opt.profile ? &cand_prof_ : nullptr;
    for (int i = 0; i < K; ++i) {
      if (co.tapes)
        cand_opt_.noise = &co.tapes[i];
      else
        cand_opt_.seed = opt.seed + std::uint64_t(i);
      cand_prof_.caches = 0;  // denoise adds its part of the caches phase to what is there
      denoise(cand_opt_, out.plans[std::size_t(i)]);
      if (PhaseTimes* prof = opt.profile) {
        // Every phase but the encoder's summed over the candidates (caches:
        // the encoding's part plus each candidate's).
        const PhaseTimes& c = cand_prof_;
#define DFP_PLAN_PHASE(name, what)                                                 \
  if (std::strcmp(#name, "normalise") != 0 && std::strcmp(#name, "encoder") != 0) { \
    if (i == 0 && std::strcmp(#name, "caches") != 0) prof->name = 0;               \
    prof->name += c.name;                                                          \
  }
#define DFP_CALL_PHASE(name, what) \
  for (int k = 0; k < c.calls; ++k) prof->name[k] = (i == 0 ? 0.0 : prof->name[k]) + c.name[k];
#include <dfp/phases.inc>
        prof->calls = c.calls;
      }
    }
  }
  if (co.score) {
    out.scores.resize(std::size_t(K));
    out.chosen = 0;
    for (int i = 0; i < K; ++i) {
      out.scores[std::size_t(i)] = co.score(out.plans[std::size_t(i)], i, co.user);
      if (out.scores[std::size_t(i)] > out.scores[std::size_t(out.chosen)]) out.chosen = i;
    }
  } else {
    out.scores.clear();
    out.chosen = 0;
  }
  if (opt.profile)
    opt.profile->total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void Session::plan(const Scene& scene, const PlanOptions& opt, Plan& out) {
  const auto t0 = std::chrono::steady_clock::now();
  encode(scene, opt);
  denoise(opt, out);
  if (opt.profile)
    opt.profile->total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace dfp
