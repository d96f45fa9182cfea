/* The C API of the DFP planner runtime, for embedders.
 *
 * An opaque immutable model (load once, share between planners) and a
 * separate per-run planner state (arena, caches, threads), defaults returned
 * by a function, encode separated from denoise — the shape of whisper.h.
 *
 *   char err[256];
 *   dfp_model* m = dfp_model_load("model.dfp", err, sizeof err);
 *   dfp_planner* p = dfp_planner_new(m, dfp_planner_default_params(), err, sizeof err);
 *   dfp_scene* s = dfp_scene_load_npz(m, "scene.npz", err, sizeof err);
 *   dfp_plan_params pp = dfp_plan_default_params(m);
 *   dfp_point traj[80];
 *   int n = dfp_plan(p, s, &pp, traj, 80, err, sizeof err);   // n points, or -1 with err set
 *
 * Every function that can fail returns NULL or -1 and writes a message
 * naming the thing that is wrong into err (when err is not NULL).
 */
#ifndef DFP_H
#define DFP_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dfp_model dfp_model;
typedef struct dfp_planner dfp_planner;
typedef struct dfp_scene dfp_scene;

typedef struct dfp_point {
  float t;        /* seconds after the current step */
  float x, y;     /* metres, ego frame */
  float heading;  /* radians */
} dfp_point;

typedef struct dfp_planner_params {
  int threads; /* default 2 */
} dfp_planner_params;

typedef struct dfp_plan_params {
  float cfg_weight;          /* w */
  float history_anneal_beta; /* beta */
  float init_noise_std;      /* sigma_init */
  int steps;
  uint64_t seed;
} dfp_plan_params;

enum { DFP_ARCH_DFP = 0, DFP_ARCH_DP = 1 };

dfp_model* dfp_model_load(const char* path, char* err, size_t err_size);
void dfp_model_free(dfp_model* model);
int dfp_model_arch(const dfp_model* model);
int dfp_model_future_len(const dfp_model* model);
/* Number of predicted neighbours (DP), 0 for DFP. */
int dfp_model_neighbors(const dfp_model* model);

dfp_planner_params dfp_planner_default_params(void);
dfp_planner* dfp_planner_new(const dfp_model* model, dfp_planner_params params, char* err, size_t err_size);
void dfp_planner_free(dfp_planner* planner);

/* The model's sampler defaults. */
dfp_plan_params dfp_plan_default_params(const dfp_model* model);

dfp_scene* dfp_scene_new(void);
dfp_scene* dfp_scene_load_npz(const dfp_model* model, const char* path, char* err, size_t err_size);
/* Copies data (C order, shape[0..ndim)) under key, a DP .npz key. 0 or -1. */
int dfp_scene_set(dfp_scene* scene, const char* key, const float* data, const int64_t* shape, int ndim, char* err,
                  size_t err_size);
void dfp_scene_free(dfp_scene* scene);

/* Validates, normalises and encodes the scene (C, r, cross-attention K/V). 0 or -1. */
int dfp_encode(dfp_planner* planner, const dfp_scene* scene, char* err, size_t err_size);
/* Samples the ego trajectory from the last encoded scene into out[0..capacity).
 * Returns the number of points (future_len), or -1. */
int dfp_denoise(dfp_planner* planner, const dfp_plan_params* params, dfp_point* out, int capacity, char* err,
                size_t err_size);
/* DP: the trajectory of predicted neighbour i (0-based) of the last denoise. */
int dfp_neighbor_trajectory(const dfp_planner* planner, int i, dfp_point* out, int capacity);
/* dfp_encode then dfp_denoise. */
int dfp_plan(dfp_planner* planner, const dfp_scene* scene, const dfp_plan_params* params, dfp_point* out,
             int capacity, char* err, size_t err_size);

#ifdef __cplusplus
}
#endif

#endif /* DFP_H */
