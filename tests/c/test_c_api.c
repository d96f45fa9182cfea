/* The C API, compiled as C99 with -pedantic -Werror: every function, with
 * good arguments, with bad ones and with NULL for every pointer (an error
 * naming the argument, never a crash).
 *
 * Usage: test_c_api model.dfp scene.npz generic.dfp args.json
 *        test_c_api --bad-isa model.dfp      (run with DFP_ISA=bogus)
 * generic.dfp: a model of sizes this build has no generated kernels for. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <dfp/dfp.h>

static int checks = 0, fails = 0;
#define EXPECT(cond)                                                     \
  do {                                                                   \
    ++checks;                                                            \
    if (!(cond)) {                                                       \
      fprintf(stderr, "%s:%d: failed: %s\n", __FILE__, __LINE__, #cond); \
      ++fails;                                                           \
    }                                                                    \
  } while (0)
/* The calling thread's last error is exactly `want`. */
#define EXPECT_ERROR(want)                                                                          \
  do {                                                                                              \
    ++checks;                                                                                       \
    if (strcmp(dfp_last_error(), (want)) != 0) {                                                    \
      fprintf(stderr, "%s:%d: last error '%s', expected '%s'\n", __FILE__, __LINE__, dfp_last_error(), \
              (want));                                                                              \
      ++fails;                                                                                      \
    }                                                                                               \
  } while (0)

static int starts_with(const char* s, const char* prefix) { return strncmp(s, prefix, strlen(prefix)) == 0; }

static int logged = 0;
static char log_text[512];
static void on_log(int level, const char* message, void* user) {
  ++logged;
  *(int*)user = level;
  strncpy(log_text, message, sizeof log_text - 1);
}

/* Every function given NULL for each pointer it takes. */
static void null_arguments(const dfp_model* m, dfp_planner* p, dfp_scene* s) {
  char err[256];
  float data[10] = {0};
  int64_t shape[1] = {10};
  int64_t no_values[2] = {0, 10};
  dfp_planner_params one = dfp_planner_default_params();
  dfp_planner* unpinned;
  int64_t sh[3];
  int cores[64];
  dfp_point pts[80];
  dfp_plan_params pp = dfp_plan_default_params(m);
  dfp_plan_params bad;

  EXPECT(dfp_model_load(NULL, err, sizeof err) == NULL);
  EXPECT(strcmp(err, "dfp_model_load: path is NULL") == 0);
  EXPECT_ERROR("dfp_model_load: path is NULL");
  EXPECT(dfp_model_load_bytes(NULL, 10, "x", err, sizeof err) == NULL);
  EXPECT_ERROR("dfp_model_load_bytes: data is NULL");
  EXPECT(dfp_model_load_bytes(data, sizeof data, NULL, err, sizeof err) == NULL);
  EXPECT_ERROR("dfp_model_load_bytes: name is NULL");
  EXPECT(dfp_model_arch(NULL) == -1);
  EXPECT_ERROR("dfp_model_arch: model is NULL");
  EXPECT(dfp_model_future_len(NULL) == -1);
  EXPECT_ERROR("dfp_model_future_len: model is NULL");
  EXPECT(dfp_model_neighbors(NULL) == -1);
  EXPECT_ERROR("dfp_model_neighbors: model is NULL");
  EXPECT(dfp_model_schema_version(NULL) == -1);
  EXPECT_ERROR("dfp_model_schema_version: model is NULL");
  EXPECT(dfp_model_signature(NULL) == NULL);
  EXPECT_ERROR("dfp_model_signature: model is NULL");
  EXPECT(dfp_model_precision(NULL) == NULL);
  EXPECT_ERROR("dfp_model_precision: model is NULL");

  EXPECT(dfp_scene_key_count(NULL) == -1);
  EXPECT_ERROR("dfp_scene_key_count: model is NULL");
  EXPECT(dfp_scene_key(NULL, 0) == NULL);
  EXPECT_ERROR("dfp_scene_key: model is NULL");
  EXPECT(dfp_scene_shape(NULL, "lanes", sh, 3, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_shape: model is NULL");
  EXPECT(dfp_scene_shape(m, NULL, sh, 3, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_shape: key is NULL");
  EXPECT(dfp_scene_shape(m, "lanes", NULL, 3, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_shape: shape is NULL");
  EXPECT(dfp_scene_new_for_model(NULL, err, sizeof err) == NULL);
  EXPECT_ERROR("dfp_scene_new_for_model: model is NULL");
  EXPECT(dfp_scene_load_npz(NULL, "x.npz", err, sizeof err) == NULL);
  EXPECT_ERROR("dfp_scene_load_npz: model is NULL");
  EXPECT(dfp_scene_load_npz(m, NULL, err, sizeof err) == NULL);
  EXPECT_ERROR("dfp_scene_load_npz: path is NULL");
  EXPECT(dfp_scene_set(NULL, "ego_current_state", data, shape, 1, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_set: scene is NULL");
  EXPECT(dfp_scene_set(s, NULL, data, shape, 1, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_set: key is NULL");
  EXPECT(dfp_scene_set(s, "ego_current_state", NULL, shape, 1, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_set: data is NULL");
  EXPECT(dfp_scene_set(s, "ego_current_state", data, NULL, 1, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_set: shape is NULL");
  /* NULL where no value would be read is refused too (it returned 0 before):
   * an array of no values, a 0-d array (a scalar) without data or shape. */
  EXPECT(dfp_scene_set(s, "static_objects", NULL, no_values, 2, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_set: data is NULL");
  EXPECT(dfp_scene_set(s, "ego_current_state", NULL, NULL, 0, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_set: data is NULL");
  EXPECT(dfp_scene_set(s, "ego_current_state", data, NULL, 0, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_scene_set: shape is NULL");

  EXPECT(dfp_planner_new(NULL, dfp_planner_default_params(), err, sizeof err) == NULL);
  EXPECT_ERROR("dfp_planner_new: model is NULL");
  EXPECT(dfp_planner_threads(NULL) == -1);
  EXPECT_ERROR("dfp_planner_threads: planner is NULL");
  EXPECT(dfp_planner_max_steps(NULL) == -1);
  EXPECT_ERROR("dfp_planner_max_steps: planner is NULL");
  EXPECT(dfp_planner_cores(NULL, cores, 64) == -1);
  EXPECT_ERROR("dfp_planner_cores: planner is NULL");
  EXPECT(dfp_planner_cores(p, NULL, 64) == -1);
  EXPECT_ERROR("dfp_planner_cores: cores is NULL");
  /* ... also for a planner with no pinned thread (it returned 0 before). */
  one.threads = 1;
  one.pin = 0;
  unpinned = dfp_planner_new(m, one, err, sizeof err);
  EXPECT(unpinned != NULL);
  EXPECT(dfp_planner_cores(unpinned, NULL, 64) == -1);
  EXPECT_ERROR("dfp_planner_cores: cores is NULL");
  dfp_planner_free(unpinned);
  EXPECT(dfp_planner_isa(NULL) == NULL);
  EXPECT_ERROR("dfp_planner_isa: planner is NULL");
  EXPECT(dfp_planner_kernel_path(NULL) == NULL);
  EXPECT_ERROR("dfp_planner_kernel_path: planner is NULL");
  EXPECT(dfp_planner_slices_run(NULL, 0) == -1);
  EXPECT_ERROR("dfp_planner_slices_run: planner is NULL");
  bad = dfp_plan_default_params(NULL);
  EXPECT(bad.steps == -1);
  EXPECT_ERROR("dfp_plan_default_params: model is NULL");

  EXPECT(dfp_encode(NULL, s, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_encode: planner is NULL");
  EXPECT(dfp_encode(p, NULL, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_encode: scene is NULL");
  EXPECT(dfp_denoise(NULL, &pp, pts, 80, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_denoise: planner is NULL");
  EXPECT(dfp_denoise(p, &pp, NULL, 80, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_denoise: out is NULL");
  EXPECT(dfp_neighbor_trajectory(NULL, 0, pts, 80) == -1);
  EXPECT_ERROR("dfp_neighbor_trajectory: planner is NULL");
  EXPECT(dfp_neighbor_trajectory(p, 0, NULL, 80) == -1);
  EXPECT_ERROR("dfp_neighbor_trajectory: out is NULL");
  EXPECT(dfp_plan(NULL, s, &pp, pts, 80, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_plan: planner is NULL");
  EXPECT(dfp_plan(p, NULL, &pp, pts, 80, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_plan: scene is NULL");
  EXPECT(dfp_plan(p, s, &pp, NULL, 80, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_plan: out is NULL");

  EXPECT(dfp_planner_phase_ms(NULL, 0) == -1.0);
  EXPECT_ERROR("dfp_planner_phase_ms: planner is NULL");
  EXPECT(dfp_planner_denoiser_calls(NULL) == -1);
  EXPECT_ERROR("dfp_planner_denoiser_calls: planner is NULL");
  EXPECT(dfp_planner_denoiser_call_ms(NULL, 0) == -1.0);
  EXPECT_ERROR("dfp_planner_denoiser_call_ms: planner is NULL");

  /* A NULL err buffer is allowed everywhere; free(NULL) is a no-op. */
  EXPECT(dfp_model_load(NULL, NULL, 0) == NULL);
  EXPECT(dfp_scene_set(s, "ego_current_state", data, shape, 9, NULL, 0) == -1);
  EXPECT_ERROR("dfp_scene_set: key 'ego_current_state': ndim = 9, expected 0 .. 8");
  dfp_model_free(NULL);
  dfp_planner_free(NULL);
  dfp_scene_free(NULL);
}

/* A scene of only the ego, at the origin heading along x, filled key by key
 * into a scene sized for the model: every other row is padding. */
static void fill_ego_only(const dfp_model* m, dfp_scene* s, int skip_key) {
  char err[256];
  int k, n = dfp_scene_key_count(m);
  for (k = 0; k < n; ++k) {
    const char* key = dfp_scene_key(m, k);
    int64_t shape[3];
    int rank = dfp_scene_shape(m, key, shape, 3, err, sizeof err), d;
    size_t count = 1;
    float* data;
    if (k == skip_key) continue;
    EXPECT(rank >= 1 && rank <= 3);
    for (d = 0; d < rank; ++d) count *= (size_t)shape[d];
    data = (float*)calloc(count, sizeof(float));
    if (strcmp(key, "ego_current_state") == 0) data[2] = 1.0f; /* cos h */
    EXPECT(dfp_scene_set(s, key, data, shape, rank, err, sizeof err) == 0);
    free(data);
  }
}

static int bad_isa(const char* model_path) {
  char err[512] = "";
  dfp_model* m = dfp_model_load(model_path, err, sizeof err);
  dfp_planner* p;
  EXPECT(m != NULL);
  p = dfp_planner_new(m, dfp_planner_default_params(), err, sizeof err);
  EXPECT(p == NULL);
  EXPECT(starts_with(err, "Planner: DFP_ISA=\"bogus\" names no ISA path (known: "));
  EXPECT(strcmp(err, dfp_last_error()) == 0);
  dfp_planner_free(p);
  dfp_model_free(m);
  printf("%d checks, %d failed\n", checks, fails);
  return fails ? 1 : 0;
}

/* Guidance through the C API: a built-in from its text, callbacks with user
 * data, on the planner and per plan, the per-plan results, the errors. */
typedef struct recorder {
  int calls, lasts;
  float shift_y; /* added to every y at the last evaluation */
  double speed;  /* |(vx, vy)| of the ego_current_state it was shown */
} recorder;
static int record(const dfp_guidance_step* st, float* delta, void* user) {
  recorder* r = (recorder*)user;
  int k;
  ++r->calls;
  r->lasts += st->last;
  r->speed = st->ego_current_state ? sqrt((double)st->ego_current_state[4] * st->ego_current_state[4] +
                                          (double)st->ego_current_state[5] * st->ego_current_state[5])
                                   : -1;
  if (r->shift_y == 0 || !st->last) return 0;
  for (k = 0; k < st->points; ++k) delta[4 * k + 1] = r->shift_y;
  return 1;
}
static int failing(const dfp_guidance_step* st, float* delta, void* user) {
  (void)st, (void)delta, (void)user;
  return -1;
}

static void guidance(const dfp_model* m, dfp_planner* p, const dfp_scene* s) {
  char err[256];
  dfp_plan_params pp = dfp_plan_default_params(m);
  dfp_point plain[80], out[80];
  recorder rec = {0, 0, 0, 0}, early = {0, 0, 0, 0};
  dfp_guidance *stop, *watch, *watch_early, *bad, *list[17];
  double limit, far = 0;
  int i;

  EXPECT(pp.guidance == NULL && pp.guidance_count == 0);
  EXPECT(dfp_plan(p, s, &pp, plain, 80, err, sizeof err) == 80);
  EXPECT(dfp_planner_guidance_count(p) == 0);

  /* Built-ins: bad text is a named error. */
  EXPECT(dfp_guidance_new("stop:decel=0", err, sizeof err) == NULL);
  EXPECT(strcmp(err, "guidance 'stop': decel = 0: expected 0 < decel <= 20 (m/s^2)") == 0);
  EXPECT(dfp_guidance_new("brake", err, sizeof err) == NULL);
  EXPECT_ERROR("guidance 'brake': unknown guidance (expected stop, centerline or start, as name:key=value,...)");
  stop = dfp_guidance_new("stop:decel=2.5", err, sizeof err);
  EXPECT(stop != NULL);

  /* A callback that changes nothing: the same bits; it sees every evaluation. */
  watch = dfp_guidance_new_callback("watch", record, &rec, 1, err, sizeof err);
  watch_early = dfp_guidance_new_callback("watch-early", record, &early, 0, err, sizeof err);
  EXPECT(watch != NULL && watch_early != NULL);
  list[0] = watch;
  list[1] = watch_early;
  pp.guidance = list;
  pp.guidance_count = 2;
  EXPECT(dfp_plan(p, s, &pp, out, 80, err, sizeof err) == 80);
  EXPECT(memcmp(out, plain, sizeof out) == 0);
  EXPECT(rec.calls == 11 && rec.lasts == 1);
  EXPECT(early.calls == 10 && early.lasts == 0); /* opted out of the last */
  EXPECT(rec.speed >= 0);
  EXPECT(dfp_planner_guidance_count(p) == 2);
  EXPECT(strcmp(dfp_planner_guidance_name(p, 1), "watch-early") == 0);
  EXPECT(dfp_planner_guidance_triggered(p, 0) == 0);

  /* Its delta at the last evaluation lands in the plan: y + 1 m. */
  rec.shift_y = 1.0f;
  pp.guidance_count = 1;
  EXPECT(dfp_plan(p, s, &pp, out, 80, err, sizeof err) == 80);
  EXPECT(dfp_planner_guidance_triggered(p, 0) == 1);
  for (i = 0; i < 80; ++i) EXPECT(out[i].x == plain[i].x && fabsf(out[i].y - plain[i].y - 1.0f) < 1e-4f);
  rec.shift_y = 0;

  /* stop on the planner, the recorder per plan: the planner's runs first;
   * every point within v^2 / (2 decel) + 1e-3 m of the ego. */
  EXPECT(dfp_planner_set_guidance(p, &stop, 1, err, sizeof err) == 0);
  EXPECT(dfp_plan(p, s, &pp, out, 80, err, sizeof err) == 80);
  EXPECT(dfp_planner_guidance_count(p) == 2);
  EXPECT(strcmp(dfp_planner_guidance_name(p, 0), "stop") == 0);
  EXPECT(strcmp(dfp_planner_guidance_name(p, 1), "watch") == 0);
  limit = rec.speed * rec.speed / (2 * 2.5);
  for (i = 0; i < 80; ++i) {
    const double d = sqrt((double)out[i].x * out[i].x + (double)out[i].y * out[i].y);
    if (d > far) far = d;
  }
  EXPECT(far <= limit + 1e-3);
  EXPECT(dfp_planner_guidance_triggered(p, 0) > 0);
  EXPECT(dfp_planner_set_guidance(p, NULL, 0, err, sizeof err) == 0);

  /* Errors: a failing callback, bad counts and entries, NULL arguments. */
  bad = dfp_guidance_new_callback("failing", failing, NULL, 1, err, sizeof err);
  list[0] = bad;
  EXPECT(dfp_plan(p, s, &pp, out, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "guidance 'failing': the callback returned -1 at evaluation 0 (expected 0 or 1)") == 0);
  pp.guidance_count = 17;
  for (i = 0; i < 17; ++i) list[i] = watch;
  EXPECT(dfp_plan(p, s, &pp, out, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_plan: guidance_count = 17, expected 0 .. 16") == 0);
  pp.guidance_count = 1;
  list[0] = NULL;
  EXPECT(dfp_plan(p, s, &pp, out, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_plan: guidance[0] is NULL") == 0);
  pp.guidance = NULL;
  EXPECT(dfp_denoise(p, &pp, out, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_denoise: guidance is NULL with guidance_count 1") == 0);
  EXPECT(dfp_planner_set_guidance(p, list, -1, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_planner_set_guidance: guidance_count = -1, expected 0 .. 16") == 0);
  EXPECT(dfp_planner_set_guidance(NULL, list, 0, err, sizeof err) == -1);
  EXPECT_ERROR("dfp_planner_set_guidance: planner is NULL");
  EXPECT(dfp_guidance_new(NULL, err, sizeof err) == NULL);
  EXPECT_ERROR("dfp_guidance_new: spec is NULL");
  EXPECT(dfp_guidance_new_callback(NULL, record, NULL, 1, err, sizeof err) == NULL);
  EXPECT_ERROR("dfp_guidance_new_callback: name is NULL");
  EXPECT(dfp_guidance_new_callback("x", NULL, NULL, 1, err, sizeof err) == NULL);
  EXPECT_ERROR("dfp_guidance_new_callback: fn is NULL");
  EXPECT(dfp_planner_guidance_count(NULL) == -1);
  EXPECT(dfp_planner_guidance_name(p, 5) == NULL);
  EXPECT_ERROR("dfp_planner_guidance_name: i = 5, the last plan has 2 guidances"); /* the failed plans left it */
  EXPECT(dfp_planner_guidance_triggered(p, -1) == -1);
  dfp_guidance_free(NULL);
  dfp_guidance_free(bad);
  dfp_guidance_free(watch_early);
  dfp_guidance_free(watch);
  dfp_guidance_free(stop);
}

/* Candidates: K trajectories from one encoding; candidate i is dfp_plan with
 * seed + i bit for bit; the score function picks the index. With K noise
 * tapes, candidate i is the one-candidate plan with tape i bit for bit. */
static double last_y(const dfp_point* t, int n, int index, void* user) {
  ++*(int*)user;
  (void)index;
  return t[n - 1].y;
}
/* dfp_small's tape: x_T [N_F = 4][4 chunk_len = 80], eps_u and eps_g [11 calls][N_H = 1][80]. */
enum { kXT = 4 * 80, kEps = 11 * 80 };
static float tape_values[3][kXT + 2 * kEps];
static void fill_tapes(dfp_noise_tape* tapes) {
  unsigned state = 12345u;
  int i, j;
  for (i = 0; i < 3; ++i) {
    float* v = tape_values[i];
    for (j = 0; j < kXT + 2 * kEps; ++j) {
      state = state * 1664525u + 1013904223u; /* values in [-2, 2) */
      v[j] = (float)((state >> 8) & 0xffff) / 16384.0f - 2.0f;
    }
    tapes[i].x_T = v, tapes[i].x_T_count = kXT;
    tapes[i].eps_u = v + kXT, tapes[i].eps_u_count = kEps;
    tapes[i].eps_g = v + kXT + kEps, tapes[i].eps_g_count = kEps;
    tapes[i].eps = NULL, tapes[i].eps_count = 0;
  }
}
static void candidates(const dfp_model* m, const dfp_scene* s) {
  char err[256];
  static dfp_point all[3 * 80];
  dfp_point one[80];
  dfp_noise_tape tapes[3], bad[3];
  dfp_plan_params pp = dfp_plan_default_params(m);
  dfp_planner_params params = dfp_planner_default_params();
  dfp_planner* p;
  int i, chosen, best = 0, calls = 0;
  EXPECT(params.max_candidates == 1);
  params.max_candidates = 65;
  EXPECT(dfp_planner_new(m, params, err, sizeof err) == NULL);
  EXPECT(strcmp(err, "Planner: max_candidates = 65, expected 1 .. 64") == 0);
  params.max_candidates = 3;
  p = dfp_planner_new(m, params, err, sizeof err);
  EXPECT(p != NULL);
  if (!p) return;
  pp.seed = 100;
  chosen = dfp_plan_candidates(p, s, &pp, 3, last_y, &calls, all, 80, err, sizeof err);
  EXPECT(chosen >= 0 && chosen < 3);
  EXPECT(calls == 3);
  for (i = 0; i < 3; ++i) {
    pp.seed = 100 + (uint64_t)i;
    EXPECT(dfp_plan(p, s, &pp, one, 80, err, sizeof err) == 80);
    EXPECT(memcmp(one, all + i * 80, sizeof one) == 0);
    if (all[i * 80 + 79].y > all[best * 80 + 79].y) best = i;
  }
  EXPECT(chosen == best);
  /* Tapes. */
  fill_tapes(tapes);
  EXPECT(dfp_plan_candidates_tapes(p, s, &pp, 3, tapes, NULL, NULL, all, 80, err, sizeof err) == 0);
  for (i = 0; i < 3; ++i) {
    EXPECT(dfp_plan_candidates_tapes(p, s, &pp, 1, tapes + i, NULL, NULL, one, 80, err, sizeof err) == 0);
    EXPECT(memcmp(one, all + i * 80, sizeof one) == 0);
  }
  EXPECT(memcmp(all, all + 80, sizeof one) != 0); /* the tapes differ, so do the plans */
  EXPECT(dfp_plan_candidates_tapes(p, s, &pp, 2, NULL, NULL, NULL, all, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_plan_candidates_tapes: tapes is NULL") == 0);
  EXPECT(dfp_plan_candidates_tapes(p, s, &pp, 4, tapes, NULL, NULL, all, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_plan_candidates_tapes: K = 4, expected 1 .. 3 (dfp_planner_params.max_candidates)") == 0);
  memcpy(bad, tapes, sizeof bad);
  bad[1].x_T = NULL;
  EXPECT(dfp_plan_candidates_tapes(p, s, &pp, 3, bad, NULL, NULL, all, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_plan_candidates_tapes: tapes[1].x_T is NULL with 320 values") == 0);
  memcpy(bad, tapes, sizeof bad);
  bad[2].eps_u_count = kEps - 1;
  EXPECT(dfp_plan_candidates_tapes(p, s, &pp, 3, bad, NULL, NULL, all, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "plan_candidates: CandidateOptions::tapes[2]: noise tape: 'eps_u' has 879 values, expected 880") == 0);
  /* Seeds: the errors. */
  EXPECT(dfp_plan_candidates(p, s, NULL, 2, NULL, NULL, all, 80, err, sizeof err) == 0);
  EXPECT(dfp_plan_candidates(p, s, NULL, 0, NULL, NULL, all, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_plan_candidates: K = 0, expected 1 .. 3 (dfp_planner_params.max_candidates)") == 0);
  EXPECT(dfp_plan_candidates(p, s, NULL, 2, NULL, NULL, all, 79, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_plan_candidates: capacity 79 is smaller than the 80 trajectory points") == 0);
  EXPECT(dfp_plan_candidates(p, s, NULL, 2, NULL, NULL, NULL, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_plan_candidates: out is NULL") == 0);
  dfp_planner_free(p);
}

int main(int argc, char** argv) {
  char err[512] = "";
  dfp_model *m, *generic;
  dfp_planner *p, *p2;
  dfp_scene *s, *bad, *sized;
  dfp_plan_params pp;
  dfp_planner_params params;
  dfp_point a[80], b[80];
  int64_t shape[3];
  float zeros[7] = {0};
  int64_t shape7[1] = {7};
  int cores[64], n, i, level = -1;
  double sum = 0;

  if (argc == 3 && strcmp(argv[1], "--bad-isa") == 0) return bad_isa(argv[2]);
  if (argc != 5) {
    fprintf(stderr, "usage: test_c_api model.dfp scene.npz generic.dfp args.json | --bad-isa model.dfp\n");
    return 2;
  }

  /* Library. */
  EXPECT(strcmp(dfp_version(), DFP_EXPECTED_VERSION) == 0);
  EXPECT(dfp_schema_version() >= 1);
  EXPECT(strcmp(dfp_last_error(), "") == 0);

  /* Model. */
  EXPECT(dfp_model_load("/nonexistent.dfp", err, sizeof err) == NULL);
  EXPECT(strcmp(err, "/nonexistent.dfp: cannot open: No such file or directory") == 0);
  EXPECT(dfp_model_load(argv[4], err, sizeof err) == NULL);
  EXPECT(strstr(err, "; it looks like a JSON file (DP's args.json?): convert a checkpoint with `dfp-export") !=
         NULL);
  m = dfp_model_load(argv[1], err, sizeof err);
  EXPECT(m != NULL);
  if (!m) {
    fprintf(stderr, "%s\n", err);
    return 1;
  }
  EXPECT(dfp_model_arch(m) == DFP_ARCH_DFP);
  EXPECT(dfp_model_future_len(m) == 80);
  EXPECT(dfp_model_neighbors(m) == 0);
  /* An fp32 model file is schema version 1 (the oldest that reads it); this runtime reads up to 3. */
  EXPECT(dfp_model_schema_version(m) == 1);
  EXPECT(dfp_schema_version() == 3);
  EXPECT(strcmp(dfp_model_precision(m), "fp32") == 0);
  EXPECT(dfp_planner_default_params().bf16_emulation == 0);
  EXPECT(dfp_planner_default_params().fp16_emulation == 0);
  EXPECT(starts_with(dfp_model_signature(m), "dfp-D"));

  /* Scene keys and shapes. */
  EXPECT(dfp_scene_key_count(m) == 8);
  EXPECT(strcmp(dfp_scene_key(m, 0), "ego_current_state") == 0);
  EXPECT(strcmp(dfp_scene_key(m, 7), "ego_agent_past") == 0);
  EXPECT(dfp_scene_key(m, 8) == NULL);
  EXPECT_ERROR("dfp_scene_key: i = 8, expected 0 .. 7");
  EXPECT(dfp_scene_shape(m, "lanes", shape, 3, err, sizeof err) == 3);
  EXPECT(shape[0] == 40 && shape[1] == 20 && shape[2] == 12);
  EXPECT(dfp_scene_shape(m, "ego_current_state", shape, 3, err, sizeof err) == 1 && shape[0] == 10);
  EXPECT(dfp_scene_shape(m, "lanes", shape, 2, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_scene_shape: key 'lanes' has rank 3, capacity is 2") == 0);
  EXPECT(dfp_scene_shape(m, "lane", shape, 3, err, sizeof err) == -1);
  EXPECT(strcmp(err, "unknown scene key 'lane'") == 0);

  /* Planner parameters. */
  params = dfp_planner_default_params();
  EXPECT(params.threads == 2 && params.pin == 1 && params.pin_caller == 0 && params.cores == NULL);
  EXPECT(params.spin_us == 50 && params.max_steps == 0);
  p = dfp_planner_new(m, params, err, sizeof err);
  EXPECT(p != NULL);
  if (!p) {
    fprintf(stderr, "%s\n", err);
    return 1;
  }
  EXPECT(dfp_planner_threads(p) == 2);
  EXPECT(dfp_planner_max_steps(p) == 20); /* max(20, the model's 10) */
  n = dfp_planner_cores(p, cores, 64);
  EXPECT(n == 0 || (n == 2 && cores[0] == -1 && cores[1] >= 0)); /* the caller is not pinned */
  EXPECT(dfp_planner_cores(p, cores, 1) == (n == 0 ? 0 : -1));
  EXPECT(dfp_planner_isa(p) != NULL && strlen(dfp_planner_isa(p)) > 0);
  EXPECT(dfp_planner_kernel_path(p) != NULL);
  EXPECT(dfp_planner_slices_run(p, 2) == -1);
  EXPECT_ERROR("dfp_planner_slices_run: member = 2, expected 0 .. 1");

  /* Plan a golden scene; re-denoise the cached encoding: same seed, same bits. */
  s = dfp_scene_load_npz(m, argv[2], err, sizeof err);
  EXPECT(s != NULL);
  pp = dfp_plan_default_params(m);
  EXPECT(pp.steps == 10);
  pp.seed = 7;
  EXPECT(dfp_plan(p, s, &pp, a, 80, err, sizeof err) == 80);
  EXPECT(isfinite(a[79].x) && fabsf(a[0].t - 0.1f) < 1e-6f);
  EXPECT(dfp_denoise(p, &pp, b, 80, err, sizeof err) == 80);
  EXPECT(memcmp(a, b, sizeof a) == 0);
  EXPECT(dfp_planner_slices_run(p, 0) > 0);
  /* Timing of the last plan: the phases, then "total". */
  EXPECT(dfp_phase_count() >= 2);
  EXPECT(strcmp(dfp_phase_name(dfp_phase_count() - 1), "total") == 0);
  EXPECT(dfp_phase_name(dfp_phase_count()) == NULL);
  EXPECT(dfp_phase_name(-1) == NULL);
  for (i = 0; i + 1 < dfp_phase_count(); ++i) {
    EXPECT(dfp_phase_name(i) != NULL);
    EXPECT(dfp_planner_phase_ms(p, i) >= 0.0);
    sum += dfp_planner_phase_ms(p, i);
  }
  EXPECT(dfp_planner_phase_ms(p, dfp_phase_count() - 1) >= sum); /* the phases lie inside the plan */
  EXPECT(dfp_planner_phase_ms(p, dfp_phase_count()) == -1.0);
  EXPECT(dfp_planner_denoiser_calls(p) == 11); /* 10 steps, both branches in one batch */
  EXPECT(dfp_planner_denoiser_call_ms(p, 10) > 0.0);
  EXPECT(dfp_planner_denoiser_call_ms(p, 11) == -1.0);
  EXPECT_ERROR("dfp_planner_denoiser_call_ms: k = 11, the last plan made 11 denoiser calls");
  /* DFP predicts no neighbours. */
  EXPECT(dfp_neighbor_trajectory(p, 0, b, 80) == -1);
  EXPECT_ERROR("dfp_neighbor_trajectory: i = 0, the last plan has 0 predicted neighbours");
  /* Too small an output buffer is an error, not an overrun. */
  EXPECT(dfp_denoise(p, &pp, b, 10, err, sizeof err) == -1);
  EXPECT(strcmp(err, "dfp_denoise: capacity 10 is smaller than the 80 trajectory points") == 0);

  /* Steps: up to the planner's max_steps, which the application chooses. */
  pp.steps = 21;
  EXPECT(dfp_plan(p, s, &pp, a, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "plan: steps = 21: expected 1 .. 20 (PlannerOptions::max_steps)") == 0);
  params.max_steps = 40;
  params.threads = 1;
  p2 = dfp_planner_new(m, params, err, sizeof err);
  EXPECT(p2 != NULL && dfp_planner_max_steps(p2) == 40);
  pp.steps = 40;
  EXPECT(dfp_plan(p2, s, &pp, a, 80, err, sizeof err) == 80);
  EXPECT(dfp_planner_denoiser_calls(p2) == 41);
  dfp_planner_free(p2);
  pp.steps = 10;
  /* Bad planner parameters name the value. */
  params = dfp_planner_default_params();
  params.threads = 0;
  EXPECT(dfp_planner_new(m, params, err, sizeof err) == NULL);
  EXPECT(strcmp(err, "Planner: threads = 0, expected 1 .. 64") == 0);
  params.threads = 2;
  cores[0] = 0;
  cores[1] = -3;
  params.cores = cores;
  EXPECT(dfp_planner_new(m, params, err, sizeof err) == NULL);
  EXPECT(strcmp(err, "Planner: cores[1] = -3, expected a CPU number 0 .. 1023") == 0);
  params = dfp_planner_default_params();
  params.spin_us = -1;
  EXPECT(dfp_planner_new(m, params, err, sizeof err) == NULL);
  EXPECT(strcmp(err, "Planner: spin_us = -1, expected 0 .. 1000000") == 0);

  /* A wrongly shaped key names the key and both shapes. */
  bad = dfp_scene_load_npz(m, argv[2], err, sizeof err);
  EXPECT(dfp_scene_set(bad, "ego_current_state", zeros, shape7, 1, err, sizeof err) == 0);
  EXPECT(dfp_plan(p, bad, &pp, a, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "scene: key 'ego_current_state' has shape [7], expected [10]") == 0);
  dfp_scene_free(bad);

  /* A scene sized for the model, filled key by key; a key not set is missing. */
  sized = dfp_scene_new_for_model(m, err, sizeof err);
  EXPECT(sized != NULL);
  fill_ego_only(m, sized, 3 /* lanes */);
  EXPECT(dfp_plan(p, sized, &pp, a, 80, err, sizeof err) == -1);
  EXPECT(strcmp(err, "scene: missing key 'lanes' (expected shape [40, 20, 12])") == 0);
  fill_ego_only(m, sized, -1);
  EXPECT(dfp_plan(p, sized, &pp, a, 80, err, sizeof err) == 80);
  EXPECT(isfinite(a[79].x) && isfinite(a[79].heading));

  /* The log callback: the one message of a model without generated kernels,
   * once; nothing when no callback is set. */
  generic = dfp_model_load(argv[3], err, sizeof err);
  EXPECT(generic != NULL);
  dfp_set_log_callback(on_log, &level);
  p2 = dfp_planner_new(generic, dfp_planner_default_params(), err, sizeof err);
  EXPECT(p2 != NULL);
  dfp_planner_free(p2);
  p2 = dfp_planner_new(generic, dfp_planner_default_params(), err, sizeof err);
  dfp_planner_free(p2);
  dfp_set_log_callback(NULL, NULL);
  EXPECT(logged == 1);
  EXPECT(level == DFP_LOG_INFO);
  EXPECT(starts_with(log_text, "no generated kernels for dfp-D48-"));
  EXPECT(strstr(log_text, " in this build; running the generic path") != NULL);
  dfp_model_free(generic);

  guidance(m, p, s);
  candidates(m, s);
  null_arguments(m, p, sized);

  dfp_scene_free(sized);
  dfp_scene_free(s);
  dfp_planner_free(p);
  dfp_model_free(m);
  printf("%d checks, %d failed\n", checks, fails);
  return fails ? 1 : 0;
}
