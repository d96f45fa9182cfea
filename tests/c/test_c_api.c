/* The C header compiles as C, and the C API plans a golden scene.
 * Usage: test_c_api model.dfp scene.npz */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "runtime/dfp.h"

static int fails = 0;
#define EXPECT(cond)                                             \
  do {                                                           \
    if (!(cond)) {                                               \
      fprintf(stderr, "%s:%d: failed: %s\n", __FILE__, __LINE__, #cond); \
      ++fails;                                                   \
    }                                                            \
  } while (0)

int main(int argc, char** argv) {
  char err[512] = "";
  if (argc != 3) {
    fprintf(stderr, "usage: test_c_api model.dfp scene.npz\n");
    return 2;
  }
  EXPECT(dfp_model_load("/nonexistent.dfp", err, sizeof err) == NULL);
  EXPECT(strcmp(err, "/nonexistent.dfp: cannot open: No such file or directory") == 0);

  dfp_model* m = dfp_model_load(argv[1], err, sizeof err);
  EXPECT(m != NULL);
  if (!m) {
    fprintf(stderr, "%s\n", err);
    return 1;
  }
  EXPECT(dfp_model_arch(m) == DFP_ARCH_DFP);
  dfp_planner* p = dfp_planner_new(m, dfp_planner_default_params(), err, sizeof err);
  dfp_scene* s = dfp_scene_load_npz(m, argv[2], err, sizeof err);
  EXPECT(p != NULL && s != NULL);
  dfp_plan_params pp = dfp_plan_default_params(m);
  EXPECT(pp.steps == 10);
  pp.seed = 7;
  dfp_point a[80], b[80];
  EXPECT(dfp_plan(p, s, &pp, a, 80, err, sizeof err) == 80);
  EXPECT(isfinite(a[79].x) && fabsf(a[0].t - 0.1f) < 1e-6f);
  /* Re-denoise the cached encoding: same seed, same bits. */
  EXPECT(dfp_denoise(p, &pp, b, 80, err, sizeof err) == 80);
  EXPECT(memcmp(a, b, sizeof a) == 0);
  /* Too small an output buffer is an error, not an overrun. */
  EXPECT(dfp_denoise(p, &pp, b, 10, err, sizeof err) == -1);
  EXPECT(strstr(err, "capacity 10") != NULL);
  /* A wrongly shaped key names the key and both shapes. */
  dfp_scene* bad = dfp_scene_load_npz(m, argv[2], err, sizeof err);
  float zeros[7] = {0};
  int64_t shape[1] = {7};
  EXPECT(dfp_scene_set(bad, "ego_current_state", zeros, shape, 1, err, sizeof err) == 0);
  EXPECT(dfp_plan(p, bad, &pp, a, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "scene: key 'ego_current_state' has shape [7], expected [10]") == 0);
  dfp_scene_free(bad);
  dfp_scene_free(s);
  dfp_planner_free(p);
  dfp_model_free(m);
  printf("%d passed, %d failed\n", fails ? 0 : 1, fails ? 1 : 0);
  return fails ? 1 : 0;
}
