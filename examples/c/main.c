/* dfp-embed-c: the C API in a C99 program, built with pkg-config against an
 * installed dfp:
 *
 *   cc -std=c99 main.c $(pkg-config --cflags --libs dfp) -o dfp-embed-c
 *   ./dfp-embed-c model.dfp [scene.npz | -] [cycles]
 *
 * Without a scene it fills a scene sized for the model key by key, as a
 * perception stack would (here: the ego alone at the origin, heading along
 * x, at 8 m/s; every other row padding), and plans `cycles` times into the
 * same buffers. It prints the last plan's end point and phase timings. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <dfp/dfp.h>

static void say(int level, const char* message, void* user) {
  (void)user;
  fprintf(stderr, "dfp-embed-c: %s: %s\n", level == DFP_LOG_WARNING ? "warning" : "note", message);
}

/* Every key the model reads, with its expected shape: zeros, then the ego. */
static int fill_scene(const dfp_model* model, dfp_scene* scene, char* err, size_t err_size) {
  int k, n = dfp_scene_key_count(model);
  for (k = 0; k < n; ++k) {
    const char* key = dfp_scene_key(model, k);
    int64_t shape[3];
    int d, rank = dfp_scene_shape(model, key, shape, 3, err, err_size), rc;
    size_t count = 1;
    float* data;
    if (rank < 0) return -1;
    for (d = 0; d < rank; ++d) count *= (size_t)shape[d];
    data = (float*)calloc(count, sizeof(float));
    if (!data) return -1;
    if (strcmp(key, "ego_current_state") == 0) {
      data[2] = 1.0f; /* cos h */
      data[4] = 8.0f; /* vx, m/s */
    }
    rc = dfp_scene_set(scene, key, data, shape, rank, err, err_size);
    free(data);
    if (rc != 0) return -1;
  }
  return 0;
}

int main(int argc, char** argv) {
  char err[512];
  dfp_model* model;
  dfp_planner* planner;
  dfp_scene* scene;
  dfp_plan_params params;
  dfp_point* traj;
  int i, n = -1, cycles = argc > 3 ? atoi(argv[3]) : 3, points, from_npz = argc > 2 && strcmp(argv[2], "-") != 0;
  if (argc < 2 || cycles < 1) {
    fprintf(stderr, "usage: dfp-embed-c model.dfp [scene.npz | -] [cycles]\n");
    return 2;
  }
  dfp_set_log_callback(say, NULL);
  printf("dfp %s (model-file schema %d)\n", dfp_version(), dfp_schema_version());
  model = dfp_model_load(argv[1], err, sizeof err);
  if (!model) {
    fprintf(stderr, "dfp-embed-c: %s\n", err);
    return 1;
  }
  planner = dfp_planner_new(model, dfp_planner_default_params(), err, sizeof err);
  scene = from_npz ? dfp_scene_load_npz(model, argv[2], err, sizeof err)
                                                : dfp_scene_new_for_model(model, err, sizeof err);
  if (!planner || !scene || (!from_npz && fill_scene(model, scene, err, sizeof err) != 0)) {
    fprintf(stderr, "dfp-embed-c: %s\n", err);
    return 1;
  }
  points = dfp_model_future_len(model);
  traj = (dfp_point*)malloc(sizeof(dfp_point) * (size_t)points);
  params = dfp_plan_default_params(model);
  for (i = 0; i < cycles; ++i) {
    params.seed = (uint64_t)i;
    n = dfp_plan(planner, scene, &params, traj, points, err, sizeof err);
    if (n < 0) {
      fprintf(stderr, "dfp-embed-c: %s\n", err);
      return 1;
    }
  }
  printf("%s on %d threads, %s path: %d plans of %d points, the last ends at (%.2f, %.2f) m, t %.1f s\n",
         dfp_model_signature(model), dfp_planner_threads(planner), dfp_planner_isa(planner), cycles, n,
         (double)traj[n - 1].x, (double)traj[n - 1].y, (double)traj[n - 1].t);
  printf("last plan [ms]:");
  for (i = 0; i < dfp_phase_count(); ++i) printf(" %s %.3f", dfp_phase_name(i), dfp_planner_phase_ms(planner, i));
  printf("\n");
  free(traj);
  dfp_scene_free(scene);
  dfp_planner_free(planner);
  dfp_model_free(model);
  return 0;
}
