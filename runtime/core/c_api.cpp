// The C API over dfp::Planner (include/dfp/dfp.h).
#include <chrono>
#include <cstring>
#include <exception>
#include <mutex>
#include <string>

#include <dfp/error.h>
#include <dfp/dfp.h>
#include "model/config.h"
#include <dfp/planner.h>

struct dfp_model {
  std::shared_ptr<const dfp::Model> m;
  std::string signature;
};
struct dfp_guidance {
  std::unique_ptr<dfp::Guidance> g;
};
struct dfp_planner {
  std::unique_ptr<dfp::Planner> p;
  std::vector<dfp::Guidance*> per_plan;  // a plan's guidances, reserved once (no allocation per plan)
  dfp::Plan last;
  dfp::Candidates candidates;  // of the last dfp_plan_candidates
  std::vector<dfp::NoiseTape> tapes;  // of the last dfp_plan_candidates_tapes (storage kept)
  dfp::PhaseTimes encoded;  // the phases of the last encode (total: its wall time)
  dfp::PhaseTimes times;    // of the last encode + denoise
};
struct dfp_scene {
  dfp::Scene s;
};

namespace {

thread_local std::string t_last_error;

void fail(char* err, std::size_t n, const char* msg) {
  t_last_error = msg;
  if (!err || n == 0) return;
  std::strncpy(err, msg, n - 1);
  err[n - 1] = '\0';
}

// Runs f(), turning every exception into `bad` with the message in err and
// dfp_last_error().
template <class R, class F>
R guard(char* err, std::size_t n, R bad, F&& f) {
  try {
    return f();
  } catch (const std::exception& e) {
    fail(err, n, e.what());
  } catch (...) {
    fail(err, n, "unknown error");
  }
  return bad;
}

// "<function>: <argument> is NULL" when p is NULL.
void need(const void* p, const char* function, const char* argument) {
  if (!p) throw dfp::Error(std::string(function) + ": " + argument + " is NULL");
}

int copy_points(const std::vector<dfp::TrajectoryPoint>& src, dfp_point* out, int capacity, const char* function) {
  if (capacity < int(src.size()))
    throw dfp::Error(std::string(function) + ": capacity " + std::to_string(capacity) + " is smaller than the " +
                     std::to_string(src.size()) + " trajectory points");
  for (std::size_t i = 0; i < src.size(); ++i) out[i] = {src[i].t, src[i].x, src[i].y, src[i].heading};
  return int(src.size());
}

dfp::PlanOptions options(const dfp_plan_params* p) {
  dfp::PlanOptions o;
  if (p) {
    o.cfg_weight = p->cfg_weight;
    o.history_anneal_beta = p->history_anneal_beta;
    o.init_noise_std = p->init_noise_std;
    o.steps = p->steps;
    o.seed = p->seed;
  }
  return o;
}

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// The timed phases of a plan (include/dfp/phases.inc) and how each is read from
// PhaseTimes (a phase of every denoiser call: the sum over the calls), then
// the whole plan.
struct Phase {
  const char* name;
  double (*ms)(const dfp::PhaseTimes&);
};
double call_sum(const double* v, int calls) {
  double s = 0;
  for (int i = 0; i < calls; ++i) s += v[i];
  return s;
}
constexpr Phase kPhases[] = {
#define DFP_PLAN_PHASE(name, what) {#name, [](const dfp::PhaseTimes& t) { return t.name; }},
#define DFP_CALL_PHASE(name, what) {#name, [](const dfp::PhaseTimes& t) { return call_sum(t.name, t.calls); }},
#include <dfp/phases.inc>
    {"total", [](const dfp::PhaseTimes& t) { return t.total; }},
};
constexpr int kPhaseCount = int(sizeof kPhases / sizeof kPhases[0]);

void encode(dfp_planner* planner, const dfp_scene* scene) {
  planner->encoded = planner->times = dfp::PhaseTimes{};
  dfp::PlanOptions o;
  o.profile = &planner->encoded;
  const auto t0 = Clock::now();
  planner->p->encode(scene->s, o);
  planner->encoded.total = ms_since(t0);
}

// The C callback behind dfp::Guidance.
class CallbackGuidance : public dfp::Guidance {
 public:
  CallbackGuidance(std::string name, dfp_guidance_fn fn, void* user, bool last)
      : name_(std::move(name)), fn_(fn), user_(user), last_(last) {}
  const char* name() const override { return name_.c_str(); }
  bool guides_last() const override { return last_; }
  bool guide(const dfp::GuidanceStep& s, float* delta) override {
    const dfp_guidance_step c{s.call,   s.calls,      int(s.last),         s.t,           s.noise_level, s.points,
                              s.trajectory, s.ego_current_state, s.route_lanes, s.route_num,   s.route_len};
    const int r = fn_(&c, delta, user_);
    if (r < 0)
      throw dfp::Error("guidance '" + name_ + "': the callback returned " + std::to_string(r) + " at evaluation " +
                       std::to_string(s.call) + " (expected 0 or 1)");
    return r > 0;
  }

 private:
  std::string name_;
  dfp_guidance_fn fn_;
  void* user_;
  bool last_;
};

// The guidances list[0 .. count) of `fn` into `dst` (reserved: no allocation).
void take_guidance(std::vector<dfp::Guidance*>& dst, dfp_guidance* const* list, int count, const char* fn) {
  if (count < 0 || count > dfp::kMaxGuidances)
    throw dfp::Error(std::string(fn) + ": guidance_count = " + std::to_string(count) + ", expected 0 .. " +
                     std::to_string(dfp::kMaxGuidances));
  if (count > 0 && !list) throw dfp::Error(std::string(fn) + ": guidance is NULL with guidance_count " + std::to_string(count));
  dst.clear();
  for (int i = 0; i < count; ++i) {
    if (!list[i]) throw dfp::Error(std::string(fn) + ": guidance[" + std::to_string(i) + "] is NULL");
    dst.push_back(list[i]->g.get());
  }
}

// Guidance i of the planner's last plan, or an error naming `fn`.
const dfp::GuidanceResult& guidance_result(const dfp_planner* planner, int i, const char* fn) {
  need(planner, fn, "planner");
  const auto& g = planner->last.guidance;
  if (i < 0 || std::size_t(i) >= g.size())
    throw dfp::Error(std::string(fn) + ": i = " + std::to_string(i) + ", the last plan has " +
                     std::to_string(g.size()) + " guidances");
  return g[std::size_t(i)];
}

int denoise(dfp_planner* planner, const dfp_plan_params* params, dfp_point* out, int capacity, const char* fn) {
  // Each denoise of one encoding adds its own phases to the encoding's.
  planner->times = planner->encoded;
  dfp::PlanOptions o = options(params);
  o.profile = &planner->times;
  take_guidance(planner->per_plan, params ? params->guidance : nullptr, params ? params->guidance_count : 0, fn);
  o.guidance.swap(planner->per_plan);  // lent for this plan, given back below
  struct GiveBack {
    std::vector<dfp::Guidance*>& a;
    std::vector<dfp::Guidance*>& b;
    ~GiveBack() { a.swap(b); }
  } give_back{o.guidance, planner->per_plan};
  const auto t0 = Clock::now();
  planner->p->denoise(o, planner->last);
  planner->times.total = planner->encoded.total + ms_since(t0);
  return copy_points(planner->last.ego, out, capacity, fn);
}

// The application's C callback, behind the C++ log handler.
std::mutex g_callback_mu;
dfp_log_callback g_callback = nullptr;
void* g_callback_user = nullptr;

void log_to_callback(dfp::LogLevel level, const char* message, void*) {
  dfp_log_callback f;
  void* user;
  {
    std::lock_guard<std::mutex> lock(g_callback_mu);
    f = g_callback, user = g_callback_user;
  }
  if (f) f(level == dfp::LogLevel::warning ? DFP_LOG_WARNING : DFP_LOG_INFO, message, user);
}

}  // namespace

extern "C" {

// ---- library ----------------------------------------------------------------

const char* dfp_version(void) { return dfp::library_version(); }
int dfp_schema_version(void) { return int(dfp::supported_schema_version()); }
const char* dfp_last_error(void) { return t_last_error.c_str(); }

void dfp_set_log_callback(dfp_log_callback callback, void* user) {
  {
    std::lock_guard<std::mutex> lock(g_callback_mu);
    g_callback = callback, g_callback_user = user;
  }
  dfp::set_log_handler(callback ? log_to_callback : nullptr);
}

// ---- model ------------------------------------------------------------------

dfp_model* dfp_model_load(const char* path, char* err, std::size_t err_size) {
  return guard(err, err_size, static_cast<dfp_model*>(nullptr), [&] {
    need(path, "dfp_model_load", "path");
    auto m = dfp::Model::load(path);
    return new dfp_model{m, m->config().signature()};
  });
}

dfp_model* dfp_model_load_bytes(const void* data, std::size_t size, const char* name, char* err,
                                std::size_t err_size) {
  return guard(err, err_size, static_cast<dfp_model*>(nullptr), [&] {
    need(data, "dfp_model_load_bytes", "data");
    need(name, "dfp_model_load_bytes", "name");
    auto m = dfp::Model::from_bytes(data, size, name);
    return new dfp_model{m, m->config().signature()};
  });
}

void dfp_model_free(dfp_model* model) { delete model; }

int dfp_model_arch(const dfp_model* m) {
  return guard(nullptr, 0, -1, [&] {
    need(m, "dfp_model_arch", "model");
    switch (m->m->config().arch) {
      case dfp::Arch::dfp: return int(DFP_ARCH_DFP);
      case dfp::Arch::dp: return int(DFP_ARCH_DP);
      case dfp::Arch::fp: return int(DFP_ARCH_FP);
    }
    return -1;
  });
}

int dfp_model_future_len(const dfp_model* m) {
  return guard(nullptr, 0, -1, [&] {
    need(m, "dfp_model_future_len", "model");
    return m->m->config().future_len;
  });
}

int dfp_model_neighbors(const dfp_model* m) {
  return guard(nullptr, 0, -1, [&] {
    need(m, "dfp_model_neighbors", "model");
    return m->m->config().arch == dfp::Arch::dp ? m->m->config().predicted_neighbor_num : 0;
  });
}

int dfp_model_schema_version(const dfp_model* m) {
  return guard(nullptr, 0, -1, [&] {
    need(m, "dfp_model_schema_version", "model");
    return int(m->m->schema_version());
  });
}

const char* dfp_model_precision(const dfp_model* m) {
  return guard(nullptr, 0, static_cast<const char*>(nullptr), [&] {
    need(m, "dfp_model_precision", "model");
    return m->m->precision().c_str();
  });
}

const char* dfp_model_signature(const dfp_model* m) {
  return guard(nullptr, 0, static_cast<const char*>(nullptr), [&] {
    need(m, "dfp_model_signature", "model");
    return m->signature.c_str();
  });
}

// ---- scene ------------------------------------------------------------------

int dfp_scene_key_count(const dfp_model* m) {
  return guard(nullptr, 0, -1, [&] {
    need(m, "dfp_scene_key_count", "model");
    return int(dfp::observation_keys(m->m->config().arch).size());
  });
}

const char* dfp_scene_key(const dfp_model* m, int i) {
  return guard(nullptr, 0, static_cast<const char*>(nullptr), [&]() -> const char* {
    need(m, "dfp_scene_key", "model");
    const auto keys = dfp::observation_keys(m->m->config().arch);
    if (i < 0 || std::size_t(i) >= keys.size())
      throw dfp::Error("dfp_scene_key: i = " + std::to_string(i) + ", expected 0 .. " +
                       std::to_string(keys.size() - 1));
    return keys.begin()[i].key;
  });
}

int dfp_scene_shape(const dfp_model* m, const char* key, int64_t* shape, int capacity, char* err,
                    std::size_t err_size) {
  return guard(err, err_size, -1, [&] {
    need(m, "dfp_scene_shape", "model");
    need(key, "dfp_scene_shape", "key");
    need(shape, "dfp_scene_shape", "shape");
    const std::vector<std::int64_t> s = dfp::scene_shape(m->m->config(), key);
    if (capacity < int(s.size()))
      throw dfp::Error(std::string("dfp_scene_shape: key '") + key + "' has rank " + std::to_string(s.size()) +
                       ", capacity is " + std::to_string(capacity));
    for (std::size_t i = 0; i < s.size(); ++i) shape[i] = s[i];
    return int(s.size());
  });
}

dfp_scene* dfp_scene_new_for_model(const dfp_model* m, char* err, std::size_t err_size) {
  return guard(err, err_size, static_cast<dfp_scene*>(nullptr), [&] {
    need(m, "dfp_scene_new_for_model", "model");
    return new dfp_scene{dfp::Scene(m->m->config())};
  });
}

dfp_scene* dfp_scene_new(void) {
  return guard(nullptr, 0, static_cast<dfp_scene*>(nullptr), [] { return new dfp_scene{}; });
}

dfp_scene* dfp_scene_load_npz(const dfp_model* m, const char* path, char* err, std::size_t err_size) {
  return guard(err, err_size, static_cast<dfp_scene*>(nullptr), [&] {
    need(m, "dfp_scene_load_npz", "model");
    need(path, "dfp_scene_load_npz", "path");
    return new dfp_scene{dfp::Scene::from_npz(path, m->m->config())};
  });
}

int dfp_scene_set(dfp_scene* scene, const char* key, const float* data, const int64_t* shape, int ndim, char* err,
                  std::size_t err_size) {
  return guard(err, err_size, -1, [&] {
    need(scene, "dfp_scene_set", "scene");
    need(key, "dfp_scene_set", "key");
    // NULL is refused for every pointer, also where no value would be read
    // (an empty or 0-d array): a NULL is a caller's bug, never a key set.
    need(data, "dfp_scene_set", "data");
    need(shape, "dfp_scene_set", "shape");
    if (ndim < 0 || ndim > 8)
      throw dfp::Error(std::string("dfp_scene_set: key '") + key + "': ndim = " + std::to_string(ndim) +
                       ", expected 0 .. 8");
    std::size_t n = 1;
    for (int i = 0; i < ndim; ++i) {
      if (shape[i] < 0)
        throw dfp::Error(std::string("dfp_scene_set: key '") + key + "': shape[" + std::to_string(i) +
                         "] = " + std::to_string(shape[i]) + " is negative");
      if (shape[i] > 0 && n > SIZE_MAX / sizeof(float) / std::size_t(shape[i]))
        throw dfp::Error(std::string("dfp_scene_set: key '") + key + "': the shape has too many values");
      n *= std::size_t(shape[i]);
    }
    scene->s.set(key, data, n, shape, std::size_t(ndim));
    return 0;
  });
}

void dfp_scene_free(dfp_scene* scene) { delete scene; }

// ---- planner ----------------------------------------------------------------

dfp_planner_params dfp_planner_default_params(void) {
  const dfp::PlannerOptions o;
  dfp_planner_params p;
  p.threads = o.threads;
  p.pin = o.pin ? 1 : 0;
  p.pin_caller = o.pin_caller ? 1 : 0;
  p.cores = nullptr;
  p.spin_us = o.spin_us;
  p.max_steps = o.max_steps;
  p.bf16_emulation = o.bf16_emulation ? 1 : 0;
  p.fp16_emulation = o.fp16_emulation ? 1 : 0;
  p.max_candidates = o.max_candidates;
  return p;
}

dfp_planner* dfp_planner_new(const dfp_model* model, dfp_planner_params params, char* err, std::size_t err_size) {
  return guard(err, err_size, static_cast<dfp_planner*>(nullptr), [&] {
    need(model, "dfp_planner_new", "model");
    dfp::PlannerOptions o;
    o.threads = params.threads;
    o.pin = params.pin != 0;
    o.pin_caller = params.pin_caller != 0;
    if (params.cores) {
      if (params.threads < 1 || params.threads > 64)
        throw dfp::Error("dfp_planner_new: threads = " + std::to_string(params.threads) + ", expected 1 .. 64");
      o.cores.assign(params.cores, params.cores + params.threads);
    }
    o.spin_us = params.spin_us;
    o.max_steps = params.max_steps;
    o.bf16_emulation = params.bf16_emulation != 0;
    o.fp16_emulation = params.fp16_emulation != 0;
    o.max_candidates = params.max_candidates == 0 ? 1 : params.max_candidates;
    auto p = std::make_unique<dfp_planner>();
    p->p = std::make_unique<dfp::Planner>(model->m, o);
    p->per_plan.reserve(dfp::kMaxGuidances);
    return p.release();
  });
}

void dfp_planner_free(dfp_planner* planner) { delete planner; }

int dfp_planner_threads(const dfp_planner* p) {
  return guard(nullptr, 0, -1, [&] {
    need(p, "dfp_planner_threads", "planner");
    return p->p->threads();
  });
}

int dfp_planner_max_steps(const dfp_planner* p) {
  return guard(nullptr, 0, -1, [&] {
    need(p, "dfp_planner_max_steps", "planner");
    return p->p->max_steps();
  });
}

int dfp_planner_cores(const dfp_planner* p, int* cores, int capacity) {
  return guard(nullptr, 0, -1, [&] {
    need(p, "dfp_planner_cores", "planner");
    need(cores, "dfp_planner_cores", "cores");  // also when no thread is pinned
    const std::vector<int>& c = p->p->cores();
    if (c.empty()) return 0;
    if (capacity < int(c.size()))
      throw dfp::Error("dfp_planner_cores: capacity " + std::to_string(capacity) + " is smaller than the " +
                       std::to_string(c.size()) + " threads");
    std::copy(c.begin(), c.end(), cores);
    return int(c.size());
  });
}

const char* dfp_planner_isa(const dfp_planner* p) {
  return guard(nullptr, 0, static_cast<const char*>(nullptr), [&] {
    need(p, "dfp_planner_isa", "planner");
    return p->p->isa();
  });
}

const char* dfp_planner_kernel_path(const dfp_planner* p) {
  return guard(nullptr, 0, static_cast<const char*>(nullptr), [&] {
    need(p, "dfp_planner_kernel_path", "planner");
    return p->p->kernel_path();
  });
}

int64_t dfp_planner_slices_run(const dfp_planner* p, int member) {
  return guard(nullptr, 0, int64_t(-1), [&] {
    need(p, "dfp_planner_slices_run", "planner");
    if (member < 0 || member >= p->p->threads())
      throw dfp::Error("dfp_planner_slices_run: member = " + std::to_string(member) + ", expected 0 .. " +
                       std::to_string(p->p->threads() - 1));
    return int64_t(p->p->slices_run(member));
  });
}

dfp_plan_params dfp_plan_default_params(const dfp_model* model) {
  dfp_plan_params p{0, 0, 0, -1, 0, nullptr, 0};
  return guard(nullptr, 0, p, [&] {
    need(model, "dfp_plan_default_params", "model");
    const auto& s = model->m->config().sampler;
    return dfp_plan_params{s.cfg_weight, s.history_anneal_beta, s.init_noise_std, s.steps, 0, nullptr, 0};
  });
}

int dfp_encode(dfp_planner* planner, const dfp_scene* scene, char* err, std::size_t err_size) {
  return guard(err, err_size, -1, [&] {
    need(planner, "dfp_encode", "planner");
    need(scene, "dfp_encode", "scene");
    encode(planner, scene);
    return 0;
  });
}

int dfp_denoise(dfp_planner* planner, const dfp_plan_params* params, dfp_point* out, int capacity, char* err,
                std::size_t err_size) {
  return guard(err, err_size, -1, [&] {
    need(planner, "dfp_denoise", "planner");
    need(out, "dfp_denoise", "out");
    return denoise(planner, params, out, capacity, "dfp_denoise");
  });
}

int dfp_neighbor_trajectory(const dfp_planner* planner, int i, dfp_point* out, int capacity) {
  return guard(nullptr, 0, -1, [&] {
    need(planner, "dfp_neighbor_trajectory", "planner");
    need(out, "dfp_neighbor_trajectory", "out");
    const auto& n = planner->last.neighbors;
    if (i < 0 || std::size_t(i) >= n.size())
      throw dfp::Error("dfp_neighbor_trajectory: i = " + std::to_string(i) + ", the last plan has " +
                       std::to_string(n.size()) + " predicted neighbours");
    return copy_points(n[std::size_t(i)], out, capacity, "dfp_neighbor_trajectory");
  });
}

int dfp_plan(dfp_planner* planner, const dfp_scene* scene, const dfp_plan_params* params, dfp_point* out,
             int capacity, char* err, std::size_t err_size) {
  return guard(err, err_size, -1, [&] {
    need(planner, "dfp_plan", "planner");
    need(scene, "dfp_plan", "scene");
    need(out, "dfp_plan", "out");
    encode(planner, scene);
    return denoise(planner, params, out, capacity, "dfp_plan");
  });
}

// ---- candidates -------------------------------------------------------------

namespace {

// dfp_plan_candidates and dfp_plan_candidates_tapes (tapes NULL: seeds).
int plan_candidates(dfp_planner* planner, const dfp_scene* scene, const dfp_plan_params* params, int K,
                    const dfp_noise_tape* tapes, dfp_candidate_score_fn score, void* user, dfp_point* out,
                    int capacity, const char* function) {
  need(planner, function, "planner");
  need(scene, function, "scene");
  need(out, function, "out");
  const int most = planner->p->max_candidates();
  if (K < 1 || K > most)
    throw dfp::Error(std::string(function) + ": K = " + std::to_string(K) + ", expected 1 .. " + std::to_string(most) +
                     " (dfp_planner_params.max_candidates)");
  const int F = planner->p->model().config().future_len;
  if (capacity < F)
    throw dfp::Error(std::string(function) + ": capacity " + std::to_string(capacity) + " is smaller than the " +
                     std::to_string(F) + " trajectory points");
  dfp::CandidateOptions co;
  if (tapes) {
    // Copied into the planner's tapes, whose storage is kept (assign reuses it).
    if (planner->tapes.size() < std::size_t(K)) planner->tapes.resize(std::size_t(K));
    for (int i = 0; i < K; ++i) {
      const dfp_noise_tape& t = tapes[i];
      dfp::NoiseTape& d = planner->tapes[std::size_t(i)];
      auto take = [&](const float* v, std::size_t n, std::vector<float>& dst, const char* name) {
        if (!v && n > 0)
          throw dfp::Error(std::string(function) + ": tapes[" + std::to_string(i) + "]." + name + " is NULL with " +
                           std::to_string(n) + " values");
        dst.assign(v, v + n);
      };
      take(t.x_T, t.x_T_count, d.x_T, "x_T");
      take(t.eps_u, t.eps_u_count, d.eps_u, "eps_u");
      take(t.eps_g, t.eps_g_count, d.eps_g, "eps_g");
      take(t.eps, t.eps_count, d.eps, "eps");
    }
    co.tapes = planner->tapes.data();
  }
  planner->encoded = planner->times = dfp::PhaseTimes{};
  dfp::PlanOptions o = options(params);
  o.profile = &planner->times;
  take_guidance(planner->per_plan, params ? params->guidance : nullptr, params ? params->guidance_count : 0,
                function);
  o.guidance.swap(planner->per_plan);
  struct GiveBack {
    std::vector<dfp::Guidance*>& a;
    std::vector<dfp::Guidance*>& b;
    ~GiveBack() { a.swap(b); }
  } give_back{o.guidance, planner->per_plan};
  dfp::Candidates& c = planner->candidates;
  planner->p->plan_candidates(scene->s, K, o, c, co);
  int chosen = 0;
  double best = 0;
  for (int i = 0; i < K; ++i) {
    dfp_point* dst = out + std::size_t(i) * std::size_t(capacity);
    copy_points(c.plans[std::size_t(i)].ego, dst, capacity, function);
    if (!score) continue;
    const double v = score(dst, F, i, user);
    if (i == 0 || v > best) best = v, chosen = i;
  }
  planner->last = c.plans[std::size_t(chosen)];  // reuses its storage
  return chosen;
}

}  // namespace

int dfp_plan_candidates(dfp_planner* planner, const dfp_scene* scene, const dfp_plan_params* params, int K,
                        dfp_candidate_score_fn score, void* user, dfp_point* out, int capacity, char* err,
                        std::size_t err_size) {
  return guard(err, err_size, -1, [&] {
    return plan_candidates(planner, scene, params, K, nullptr, score, user, out, capacity, "dfp_plan_candidates");
  });
}

int dfp_plan_candidates_tapes(dfp_planner* planner, const dfp_scene* scene, const dfp_plan_params* params, int K,
                              const dfp_noise_tape* tapes, dfp_candidate_score_fn score, void* user, dfp_point* out,
                              int capacity, char* err, std::size_t err_size) {
  return guard(err, err_size, -1, [&] {
    need(tapes, "dfp_plan_candidates_tapes", "tapes");
    return plan_candidates(planner, scene, params, K, tapes, score, user, out, capacity, "dfp_plan_candidates_tapes");
  });
}

// ---- guidance ---------------------------------------------------------------

dfp_guidance* dfp_guidance_new(const char* spec, char* err, std::size_t err_size) {
  return guard(err, err_size, static_cast<dfp_guidance*>(nullptr), [&] {
    need(spec, "dfp_guidance_new", "spec");
    auto g = std::make_unique<dfp_guidance>();
    g->g = dfp::make_guidance(spec);
    return g.release();
  });
}

dfp_guidance* dfp_guidance_new_callback(const char* name, dfp_guidance_fn fn, void* user, int guides_last, char* err,
                                        std::size_t err_size) {
  return guard(err, err_size, static_cast<dfp_guidance*>(nullptr), [&] {
    need(name, "dfp_guidance_new_callback", "name");
    need(reinterpret_cast<const void*>(fn), "dfp_guidance_new_callback", "fn");
    auto g = std::make_unique<dfp_guidance>();
    g->g = std::make_unique<CallbackGuidance>(name, fn, user, guides_last != 0);
    return g.release();
  });
}

void dfp_guidance_free(dfp_guidance* guidance) { delete guidance; }

int dfp_planner_set_guidance(dfp_planner* planner, dfp_guidance* const* list, int count, char* err,
                             std::size_t err_size) {
  return guard(err, err_size, -1, [&] {
    need(planner, "dfp_planner_set_guidance", "planner");
    std::vector<dfp::Guidance*> v;
    v.reserve(dfp::kMaxGuidances);
    take_guidance(v, list, count, "dfp_planner_set_guidance");
    planner->p->set_guidance(v);
    return 0;
  });
}

int dfp_planner_guidance_count(const dfp_planner* planner) {
  return guard(nullptr, 0, -1, [&] {
    need(planner, "dfp_planner_guidance_count", "planner");
    return int(planner->last.guidance.size());
  });
}

const char* dfp_planner_guidance_name(const dfp_planner* planner, int i) {
  return guard(nullptr, 0, static_cast<const char*>(nullptr),
               [&] { return guidance_result(planner, i, "dfp_planner_guidance_name").name.c_str(); });
}

int dfp_planner_guidance_triggered(const dfp_planner* planner, int i) {
  return guard(nullptr, 0, -1, [&] { return guidance_result(planner, i, "dfp_planner_guidance_triggered").calls; });
}

// ---- timing -----------------------------------------------------------------

int dfp_phase_count(void) { return kPhaseCount; }

const char* dfp_phase_name(int i) {
  if (i < 0 || i >= kPhaseCount) {
    fail(nullptr, 0, ("dfp_phase_name: i = " + std::to_string(i) + ", expected 0 .. " +
                      std::to_string(kPhaseCount - 1)).c_str());
    return nullptr;
  }
  return kPhases[i].name;
}

double dfp_planner_phase_ms(const dfp_planner* p, int i) {
  return guard(nullptr, 0, -1.0, [&] {
    need(p, "dfp_planner_phase_ms", "planner");
    if (i < 0 || i >= kPhaseCount)
      throw dfp::Error("dfp_planner_phase_ms: i = " + std::to_string(i) + ", expected 0 .. " +
                       std::to_string(kPhaseCount - 1));
    return kPhases[i].ms(p->times);
  });
}

int dfp_planner_denoiser_calls(const dfp_planner* p) {
  return guard(nullptr, 0, -1, [&] {
    need(p, "dfp_planner_denoiser_calls", "planner");
    return p->times.calls;
  });
}

double dfp_planner_denoiser_call_ms(const dfp_planner* p, int k) {
  return guard(nullptr, 0, -1.0, [&] {
    need(p, "dfp_planner_denoiser_call_ms", "planner");
    if (k < 0 || k >= p->times.calls)
      throw dfp::Error("dfp_planner_denoiser_call_ms: k = " + std::to_string(k) + ", the last plan made " +
                       std::to_string(p->times.calls) + " denoiser calls");
    return p->times.denoiser[k];
  });
}

}  // extern "C"
