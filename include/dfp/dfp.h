/* The C API of the DFP planner runtime, for embedders (C99; the C++ API is
 * include/dfp/planner.h, and this is a thin layer over it).
 *
 * An opaque immutable model (load once, share between planners) and a
 * separate per-run planner state (arena, caches, threads), defaults returned
 * by a function, encode separated from denoise — the shape of whisper.h.
 *
 *   char err[256];
 *   dfp_model* m = dfp_model_load("model.dfp", err, sizeof err);
 *   dfp_planner* p = dfp_planner_new(m, dfp_planner_default_params(), err, sizeof err);
 *   dfp_scene* s = dfp_scene_new_for_model(m, err, sizeof err);   // storage for every key
 *   dfp_plan_params pp = dfp_plan_default_params(m);
 *   dfp_point traj[80];
 *   for (;;) {                                                   // each cycle
 *     dfp_scene_set(s, "lanes", lanes, shape, 3, err, sizeof err);   // ... every key, in place
 *     int n = dfp_plan(p, s, &pp, traj, 80, err, sizeof err);   // n points, or -1 with err set
 *   }
 *
 * The scene's keys, shapes, units and frame: docs/scene.md (installed beside
 * this header's package as share/doc/dfp/scene.md); dfp_scene_key() and
 * dfp_scene_shape() give them for a model.
 *
 * Errors: every function that can fail returns NULL or -1 (or says below
 * what it returns) and writes a message naming the argument or the value
 * that is wrong into err when err is not NULL, and into the calling thread's
 * dfp_last_error(). A NULL argument is such an error, never a crash; the
 * dfp_*_free functions accept NULL and do nothing. The library writes nothing
 * to stderr or stdout: its messages go to dfp_set_log_callback's callback.
 *
 * Threads: a dfp_model may be shared by any number of planners and threads;
 * a dfp_planner or dfp_scene is used by one thread at a time.
 */
#ifndef DFP_H
#define DFP_H

#include <stddef.h>
#include <stdint.h>

#include <dfp/export.h>

#ifdef __cplusplus
extern "C" {
#endif
/* Every function below is exported from libdfp.so (include/dfp/export.h). */
#if defined(__GNUC__) || defined(__clang__)
#pragma GCC visibility push(default)
#endif

typedef struct dfp_model dfp_model;
typedef struct dfp_planner dfp_planner;
typedef struct dfp_scene dfp_scene;

/* ---- library ------------------------------------------------------------ */

/* The library's version, "major.minor.patch". */
const char* dfp_version(void);
/* The newest model-file schema version this library reads (and dfp-export writes). */
int dfp_schema_version(void);
/* The message of the calling thread's last failed call ("" if none). Valid
 * until that thread's next failing call. */
const char* dfp_last_error(void);

enum { DFP_LOG_INFO = 0, DFP_LOG_WARNING = 1 };
/* Receives the library's messages (level DFP_LOG_*); NULL (the default)
 * drops them. Called from the thread that caused the message; `user` is
 * passed back unchanged. */
typedef void (*dfp_log_callback)(int level, const char* message, void* user);
void dfp_set_log_callback(dfp_log_callback callback, void* user);

/* ---- model -------------------------------------------------------------- */

enum { DFP_ARCH_DFP = 0, DFP_ARCH_DP = 1, DFP_ARCH_FP = 2 /* Flow Planner */ };

dfp_model* dfp_model_load(const char* path, char* err, size_t err_size);
/* The same checks on a model file in memory (copied; name names it in errors). */
dfp_model* dfp_model_load_bytes(const void* data, size_t size, const char* name, char* err, size_t err_size);
void dfp_model_free(dfp_model* model);
/* DFP_ARCH_DFP, DFP_ARCH_DP or DFP_ARCH_FP; -1 for a NULL model (as every query below). */
int dfp_model_arch(const dfp_model* model);
/* Trajectory points per plan (8 s at 10 Hz: 80). */
int dfp_model_future_len(const dfp_model* model);
/* Number of predicted neighbours (DP), 0 for DFP. */
int dfp_model_neighbors(const dfp_model* model);
/* The schema version of the model's file. */
int dfp_model_schema_version(const dfp_model* model);
/* The linear layers' precision: "fp32", "bf16", "fp16" or "encoder=bf16,decoder=fp32"
 * (docs/precision.md); valid while the model lives. NULL for NULL. */
const char* dfp_model_precision(const dfp_model* model);
/* "dfp-D192-H6-E3-L3-A32x21-..." (every size); valid while the model lives. NULL for NULL. */
const char* dfp_model_signature(const dfp_model* model);

/* ---- scene -------------------------------------------------------------- */

/* The keys the model reads, i = 0 .. dfp_scene_key_count(model) - 1, in the
 * order of docs/scene.md; NULL outside the range. */
int dfp_scene_key_count(const dfp_model* model);
const char* dfp_scene_key(const dfp_model* model, int i);
/* The shape the model expects for `key` into shape[0 .. capacity): returns
 * the rank (at most 3), or -1 (an unknown key, capacity too small). */
int dfp_scene_shape(const dfp_model* model, const char* key, int64_t* shape, int capacity, char* err,
                    size_t err_size);

/* A scene sized for the model: storage for every key it reads, so that
 * dfp_scene_set with the expected shapes copies in place and allocates
 * nothing. A key counts as missing until it is set. */
dfp_scene* dfp_scene_new_for_model(const dfp_model* model, char* err, size_t err_size);
/* An empty scene of no model (each key gets its storage at its first set). */
dfp_scene* dfp_scene_new(void);
dfp_scene* dfp_scene_load_npz(const dfp_model* model, const char* path, char* err, size_t err_size);
/* Copies data (C order, float32, shape[0 .. ndim)) under key, a DP .npz key.
 * 0 or -1. Whether key and shape suit the model is checked when planning.
 * data and shape must not be NULL, also for an array of no values or of
 * rank 0 (pass any valid pointer): a NULL is refused, never stored. */
int dfp_scene_set(dfp_scene* scene, const char* key, const float* data, const int64_t* shape, int ndim, char* err,
                  size_t err_size);
void dfp_scene_free(dfp_scene* scene);

/* ---- planner ------------------------------------------------------------ */

typedef struct dfp_planner_params {
  int threads;      /* default 2: the calling thread and threads - 1 of the planner's own */
  int pin;          /* default 1: pin each of the planner's own threads to one CPU */
  int pin_caller;   /* default 0: leave the calling thread's CPU affinity alone; 1: pin it
                     * too (to cores[0]), restored by dfp_planner_free on the same thread */
  const int* cores; /* NULL (the first `threads` CPUs of the process), or `threads` CPU numbers */
  int spin_us;      /* default 50: how long an idle planner thread spins before it sleeps */
  int max_steps;    /* default 0: max(20, the model's steps); the largest steps a plan may ask, <= 1000 */
  int bf16_emulation; /* default 0: a bf16 model on a CPU without AVX512-BF16 is an error; 1: run it
                       * on the emulated fallback (docs/precision.md) */
  int fp16_emulation; /* default 0: an fp16 model on a CPU without an fp16 GEMM (aarch64 FEAT_FHM) is
                       * an error; 1: run it on the emulated fallback (docs/precision.md) */
  int max_candidates; /* default 1 (0 also means 1): the most candidates a dfp_plan_candidates call may
                       * ask for, 1 .. 64 (their buffers are made with the planner's) */
} dfp_planner_params;

dfp_planner_params dfp_planner_default_params(void);
dfp_planner* dfp_planner_new(const dfp_model* model, dfp_planner_params params, char* err, size_t err_size);
void dfp_planner_free(dfp_planner* planner);
int dfp_planner_threads(const dfp_planner* planner);
/* The largest `steps` the planner takes (its max_steps). */
int dfp_planner_max_steps(const dfp_planner* planner);
/* The CPU of each thread into cores[0 .. capacity), -1 for an unpinned one:
 * returns the number of threads, 0 when none is pinned, or -1. */
int dfp_planner_cores(const dfp_planner* planner, int* cores, int capacity);
/* The instruction-set path ("avx2", ...) and the kernel path ("generic", or
 * the generator of the size-specialised kernels); valid while the planner lives. */
const char* dfp_planner_isa(const dfp_planner* planner);
const char* dfp_planner_kernel_path(const dfp_planner* planner);
/* Slices of parallel work thread `member` (0 = the calling thread) has run. */
int64_t dfp_planner_slices_run(const dfp_planner* planner, int member);

/* ---- guidance (docs/guidance.md) ----------------------------------------- */

/* A guidance corrects the planner's prediction of the clean trajectory after
 * every denoiser evaluation (the last one included unless it opts out): it
 * reads the CFG-fused prediction, de-normalised, and writes a delta in the
 * same units (the runtime adds it, in normalised units, and goes on). A
 * built-in from its text ("stop:decel=2.5", "centerline:weight=1",
 * "start:distance=5"), or your function with user data. */
typedef struct dfp_guidance dfp_guidance;

typedef struct dfp_guidance_step {
  int call, calls; /* evaluation call of calls (0-based) */
  int last;        /* call == calls - 1 */
  double t;        /* DFP/DP: diffusion time (1 noise .. 1e-3); Flow Planner: flow time (0 noise .. < 1) */
  double noise_level; /* DFP/DP: sqrt(1 - a(t)^2); Flow Planner: 1 - t */
  int points;      /* future points F */
  const float* trajectory; /* [points][4]: x, y (m, ego frame), cos h, sin h; earlier guidances' deltas added */
  const float* ego_current_state; /* [10] raw, or NULL when the scene has none */
  const float* route_lanes;       /* [route_num][route_len][12] raw */
  int route_num, route_len;
} dfp_guidance_step;

/* Writes delta[points][4] (zero on entry) and returns 1, or returns 0 (no
 * change), or a negative number (the plan fails with a message naming the
 * guidance). Called on the thread that plans. */
typedef int (*dfp_guidance_fn)(const dfp_guidance_step* step, float* delta, void* user);

/* A built-in from its text; NULL + err on a bad name, parameter or value. */
dfp_guidance* dfp_guidance_new(const char* spec, char* err, size_t err_size);
/* Your function: name names it in the plan's results and in errors;
 * guides_last 0 skips the plan's last evaluation. */
dfp_guidance* dfp_guidance_new_callback(const char* name, dfp_guidance_fn fn, void* user, int guides_last, char* err,
                                        size_t err_size);
void dfp_guidance_free(dfp_guidance* guidance);
/* Guidances run in every plan of the planner, ahead of a plan's own (count
 * 0 removes them; at most 16 in all). Not copied: keep them alive. 0 or -1. */
int dfp_planner_set_guidance(dfp_planner* planner, dfp_guidance* const* list, int count, char* err, size_t err_size);
/* The last plan's guidances (the planner's, then the plan's): how many, the
 * name of guidance i, and at how many evaluations it changed the prediction
 * (0: it did not trigger); -1 / NULL outside the range. */
int dfp_planner_guidance_count(const dfp_planner* planner);
const char* dfp_planner_guidance_name(const dfp_planner* planner, int i);
int dfp_planner_guidance_triggered(const dfp_planner* planner, int i);

typedef struct dfp_plan_params {
  float cfg_weight;          /* w (DFP) */
  float history_anneal_beta; /* beta (DFP) */
  float init_noise_std;      /* sigma_init */
  int steps;                 /* 1 .. dfp_planner_max_steps */
  uint64_t seed;
  dfp_guidance* const* guidance; /* this plan's guidances after the planner's (default NULL) */
  int guidance_count;            /* default 0 */
} dfp_plan_params;

/* The model's sampler defaults (steps = -1 for a NULL model: no plan takes it). */
dfp_plan_params dfp_plan_default_params(const dfp_model* model);

typedef struct dfp_point {
  float t;        /* seconds after the current step */
  float x, y;     /* metres, ego frame (x forward, y left) */
  float heading;  /* radians, counter-clockwise from x */
} dfp_point;

/* Validates, normalises and encodes the scene (C, r, cross-attention K/V). 0 or -1. */
int dfp_encode(dfp_planner* planner, const dfp_scene* scene, char* err, size_t err_size);
/* Samples the ego trajectory from the last encoded scene into out[0..capacity).
 * params NULL: the model's defaults with seed 0. Returns the number of
 * points (future_len), or -1. */
int dfp_denoise(dfp_planner* planner, const dfp_plan_params* params, dfp_point* out, int capacity, char* err,
                size_t err_size);
/* DP: the trajectory of predicted neighbour i (0-based) of the last denoise;
 * it is the agent in slot i of neighbor_agents_past. Points, or -1. */
int dfp_neighbor_trajectory(const dfp_planner* planner, int i, dfp_point* out, int capacity);
/* dfp_encode then dfp_denoise. */
int dfp_plan(dfp_planner* planner, const dfp_scene* scene, const dfp_plan_params* params, dfp_point* out,
             int capacity, char* err, size_t err_size);

/* ---- candidates ----------------------------------------------------------- */

/* The score of candidate `index` (higher is better). */
typedef double (*dfp_candidate_score_fn)(const dfp_point* trajectory, int points, int index, void* user);
/* K candidate trajectories (1 <= K <= the planner's max_candidates) of one
 * scene from one encoding: candidate i samples with seed params->seed + i
 * (NULL params: the model's defaults, seed 0) and is bit for bit what
 * dfp_plan gives with that seed; it goes to out[i * capacity ...] (capacity
 * >= future_len). Returns the chosen index (the highest score, the first on
 * ties; 0 without score), or -1. The planner's last plan
 * (dfp_neighbor_trajectory, guidance results) is the chosen one; the timings
 * are the encoding's and the candidates' decoding. */
int dfp_plan_candidates(dfp_planner* planner, const dfp_scene* scene, const dfp_plan_params* params, int K,
                        dfp_candidate_score_fn score, void* user, dfp_point* out, int capacity, char* err,
                        size_t err_size);

/* A noise tape (MODEL.md section 5, "Noise tape"): the values the planner's
 * own generator would draw, C order, unscaled. DFP: x_T [N_F][4 chunk_len],
 * eps_u and eps_g [steps + 1][N_H][4 chunk_len]; DP: eps [P][future_len][4];
 * Flow Planner: x_T, its x_init [K][action_len][4]. An entry the model does
 * not read may be NULL with count 0; the others are checked (count and
 * finite values, a named error). */
typedef struct dfp_noise_tape {
  const float* x_T;
  size_t x_T_count;
  const float* eps_u;
  size_t eps_u_count;
  const float* eps_g;
  size_t eps_g_count;
  const float* eps;
  size_t eps_count;
} dfp_noise_tape;

/* dfp_plan_candidates with candidate i's noise from tapes[i] (K tapes)
 * instead of a seed (params->seed is not used): candidate i is bit for bit
 * the plan with that tape. The tapes are copied into the planner's storage
 * (no allocation once it has held K tapes of these sizes). */
int dfp_plan_candidates_tapes(dfp_planner* planner, const dfp_scene* scene, const dfp_plan_params* params, int K,
                              const dfp_noise_tape* tapes, dfp_candidate_score_fn score, void* user, dfp_point* out,
                              int capacity, char* err, size_t err_size);

/* ---- timing of the last plan -------------------------------------------- */

/* The phases a plan is timed in, i = 0 .. dfp_phase_count() - 1, in the
 * order a plan runs them, then "total" (the whole plan); NULL outside. */
int dfp_phase_count(void);
const char* dfp_phase_name(int i);
/* Wall time in milliseconds of phase i of the planner's last plan (a phase
 * run once per denoiser call: the sum over the calls); -1 outside the range.
 * dfp_encode times the encoder phases, dfp_denoise the others. */
double dfp_planner_phase_ms(const dfp_planner* planner, int i);
/* Denoiser calls of the last denoise, and the time of call k of them. */
int dfp_planner_denoiser_calls(const dfp_planner* planner);
double dfp_planner_denoiser_call_ms(const dfp_planner* planner, int k);

#if defined(__GNUC__) || defined(__clang__)
#pragma GCC visibility pop
#endif
#ifdef __cplusplus
}
#endif

#endif /* DFP_H */
