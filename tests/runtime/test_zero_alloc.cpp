// plan() allocates nothing and creates no thread once the planner is
// constructed and has planned once (the Plan's vectors get their size).
// malloc and friends, operator new (which calls malloc in libstdc++) and
// pthread_create are interposed and counted while `counting` is set
// (examples/embed/count_allocations.h, the counter dfp-embed uses).
#include <doctest/doctest.h>
#include <dlfcn.h>
#include <pthread.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <string_view>
#include <thread>
#include <vector>

#include "kernels/bf16.h"
#include "kernels/f16.h"
#include "model/model_file.h"
#include <dfp/dfp.h>
#include "tests/common/cases.h"
#include "tests/common/fp_case.h"

#include "examples/embed/count_allocations.h"  // malloc and friends, counted

namespace {
std::atomic<long> threads_created{0};
}  // namespace

extern "C" {
int pthread_create(pthread_t* t, const pthread_attr_t* a, void* (*f)(void*), void* arg) {
  if (count_allocations::counting.load()) threads_created.fetch_add(1);
  using Fn = int (*)(pthread_t*, const pthread_attr_t*, void* (*)(void*), void*);
  static Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "pthread_create"));
  return real(t, a, f, arg);
}
}

using namespace dfp;

namespace {

struct Counted {
  long allocs, threads;
};
template <class F>
Counted count(F&& f) {
  count_allocations::calls = 0;
  threads_created = 0;
  count_allocations::counting = true;
  f();
  count_allocations::counting = false;
  return {count_allocations::calls.load(), threads_created.load()};
}

// The golden case of each architecture: DFP, DP, Flow Planner.
constexpr const char* kCases[] = {"dfp_small", "dp_small", "fp_small"};

// Its model file, exported once.
const std::vector<std::uint8_t>& model_bytes(const std::string& name) {
  static std::map<std::string, std::vector<std::uint8_t>> cache;
  auto& b = cache[name];
  if (b.empty()) b = name == "fp_small" ? test::fp_model_bytes(test::fp_config()) : test::export_case(name);
  return b;
}
std::shared_ptr<const Model> model_of(const std::string& name) {
  const auto& b = model_bytes(name);
  return Model::from_bytes(b.data(), b.size(), name);
}
Scene typical_scene(const std::string& name, const Config& c) {
  return Scene::from_npz(test::data(name + "/scene_2.npz"), c);
}

}  // namespace

TEST_CASE("the interposers really count") {
  auto c = count([] {
    void* p = std::malloc(100);
    std::free(p);
    auto* q = new int[4];
    delete[] q;
    std::thread t([] {});
    t.join();
  });
  CHECK(c.allocs >= 2);
  CHECK(c.threads == 1);
}

TEST_CASE("plan() allocates nothing and creates no thread after the first plan, every architecture, both kernel sets") {
  for (const std::string name : kCases) {
    CAPTURE(name);
    auto model = model_of(name);
    for (KernelPath kernels : {KernelPath::automatic, KernelPath::generic}) {
      PlannerOptions po;  // 2 threads, pinned when the CPUs allow
      po.kernels = kernels;
      Planner planner(model, po);
      CAPTURE(std::string(planner.kernel_path()));
      Scene worst = Scene::worst_case(model->config());
      Scene typical = typical_scene(name, model->config());
      PlanOptions o;
      PhaseTimes prof;
      o.profile = &prof;
      Plan plan;
      planner.plan(worst, o, plan);  // warm-up: the Plan's vectors get their size
      auto c = count([&] {
        for (int i = 0; i < 3; ++i) {
          o.seed = std::uint64_t(i);
          planner.plan(i % 2 ? typical : worst, o, plan);
        }
        o.cfg_weight = 0.0f;  // DFP: unguided only
        planner.plan(worst, o, plan);
        o.cfg_weight = 1.0f;  // guided (Flow Planner: conditional) only
        planner.plan(worst, o, plan);
        o.cfg_weight.reset();
        o.steps = 5;  // another schedule, within max_steps
        planner.plan(worst, o, plan);
        o.steps.reset();
        planner.encode(typical, o);
        planner.denoise(o, plan);
      });
      CHECK(c.allocs == 0);
      CHECK(c.threads == 0);
      CHECK(plan.ego.size() == 80);
    }
  }
}

TEST_CASE("a scene refreshed in place every cycle: set() and plan() allocate nothing, every architecture") {
  for (const std::string name : kCases) {
    CAPTURE(name);
    auto model = model_of(name);
    const Config& c = model->config();
    // Two sources the loop alternates between, as perception would refresh
    // the arrays: the worst case and a golden scene, perturbed per cycle.
    const Scene worst = Scene::worst_case(c);
    const Scene typical = typical_scene(name, c);
    std::vector<std::vector<float>> buffers;
    for (const auto& k : observation_keys(c.arch)) buffers.push_back(worst.find(k.key)->data);
    Scene live(c);  // storage for every key, sized from the model
    Planner planner(model);
    PlanOptions o;
    Plan plan;
    auto refresh = [&](const Scene& from, int cycle) {
      std::size_t i = 0;
      for (const auto& k : observation_keys(c.arch)) {
        const SceneArray& a = *from.find(k.key);
        std::vector<float>& buf = buffers[i++];
        std::copy(a.data.begin(), a.data.end(), buf.begin());
        // The ego moves, and so does the first lane point (Flow Planner reads no ego position).
        if (std::string_view(k.key) == "ego_current_state" || std::string_view(k.key) == "lanes")
          buf[0] += 0.01f * float(cycle);
        live.set(k.key, buf.data(), buf.size(), a.shape.data(), a.shape.size());
      }
    };
    refresh(worst, 0);
    planner.plan(live, o, plan);  // warm-up: the Plan's vectors get their size
    const Plan first = plan;
    auto counted = count([&] {
      for (int cycle = 1; cycle <= 6; ++cycle) {
        refresh(cycle % 2 ? typical : worst, cycle);
        planner.plan(live, o, plan);
      }
    });
    CHECK(counted.allocs == 0);
    CHECK(counted.threads == 0);
    // The scene really changed: the last plan (worst case, moved) differs from the first.
    CHECK(plan.ego.size() == first.ego.size());
    CHECK(plan.ego_norm != first.ego_norm);
    // A sized scene's key counts as missing until it is set.
    const std::string missing = c.arch == Arch::fp ? "scene: missing key 'neighbor_agents_past' (expected shape [16, 21, 11])"
                                                   : "scene: missing key 'ego_current_state' (expected shape [10])";
    CHECK_THROWS_WITH_AS(planner.plan(Scene(c)), missing.c_str(), Error);
  }
}

// The C API (include/dfp/dfp.h) as a C embedder runs its cycle: dfp_scene_set
// for every key from the application's own arrays, dfp_plan into its own
// points, DP's neighbours, the phase timings, and encode + denoise.
TEST_CASE("through the C API: dfp_scene_set, dfp_plan and dfp_encode/dfp_denoise allocate nothing, every architecture") {
  for (const std::string name : kCases) {
    CAPTURE(name);
    const std::vector<std::uint8_t> bytes = model_bytes(name);
    char err[256] = "";
    dfp_model* m = dfp_model_load_bytes(bytes.data(), bytes.size(), name.c_str(), err, sizeof err);
    REQUIRE_MESSAGE(m, err);
    dfp_planner* p = dfp_planner_new(m, dfp_planner_default_params(), err, sizeof err);
    REQUIRE_MESSAGE(p, err);
    dfp_scene* live = dfp_scene_new_for_model(m, err, sizeof err);
    REQUIRE_MESSAGE(live, err);
    // The application's arrays: the worst case and a golden scene.
    auto cpp = Model::from_bytes(bytes.data(), bytes.size(), name);
    const Config& c = cpp->config();
    const Scene sources[2] = {Scene::worst_case(c), typical_scene(name, c)};
    const int keys = dfp_scene_key_count(m);
    REQUIRE(keys == int(observation_keys(c.arch).size()));
    std::vector<std::vector<float>> data[2];
    std::vector<std::vector<std::int64_t>> shapes;
    for (int i = 0; i < keys; ++i) {
      const SceneArray& a = *sources[0].find(dfp_scene_key(m, i));
      shapes.emplace_back(a.shape.begin(), a.shape.end());
      for (int s = 0; s < 2; ++s) data[s].push_back(sources[s].find(dfp_scene_key(m, i))->data);
    }
    const int F = dfp_model_future_len(m), neighbors = dfp_model_neighbors(m);
    CHECK(neighbors == (c.arch == Arch::dp ? c.predicted_neighbor_num : 0));
    const std::size_t points = std::size_t(F);
    std::vector<dfp_point> traj(points), first(points), neighbor(points);
    dfp_plan_params pp = dfp_plan_default_params(m);
    // Every result of the counted cycles, checked after counting (a check may allocate).
    constexpr int kCycles = 6;
    int rc[kCycles][4] = {};
    auto cycle = [&](int k) {
      int* r = rc[k];
      const int s = k % 2;
      for (int i = 0; i < keys; ++i)
        r[0] |= dfp_scene_set(live, dfp_scene_key(m, i), data[s][std::size_t(i)].data(), shapes[std::size_t(i)].data(),
                              int(shapes[std::size_t(i)].size()), err, sizeof err);
      pp.seed = std::uint64_t(k);
      r[1] = dfp_plan(p, live, &pp, traj.data(), F, err, sizeof err);
      for (int i = 0; i < neighbors; ++i)
        r[2] |= dfp_neighbor_trajectory(p, i, neighbor.data(), F) == F ? 0 : 1;
      volatile double ms = 0;
      for (int i = 0; i < dfp_phase_count(); ++i) ms = ms + dfp_planner_phase_ms(p, i);
      r[3] = dfp_encode(p, live, err, sizeof err) | (dfp_denoise(p, &pp, traj.data(), F, err, sizeof err) == F ? 0 : 1);
    };
    cycle(0);  // warm-up
    REQUIRE_MESSAGE(rc[0][1] == F, err);
    first = traj;
    const Counted counted = count([&] {
      for (int k = 1; k < kCycles; ++k) cycle(k);
    });
    CHECK(counted.allocs == 0);
    CHECK(counted.threads == 0);
    for (int k = 0; k < kCycles; ++k) {
      CAPTURE(k);
      CHECK(rc[k][0] == 0);
      CHECK(rc[k][1] == F);
      CHECK(rc[k][2] == 0);
      CHECK(rc[k][3] == 0);
    }
    // The scenes and seeds changed the plan: the last (the golden scene) is not the first (the worst case).
    CHECK(std::memcmp(first.data(), traj.data(), traj.size() * sizeof(dfp_point)) != 0);
    dfp_scene_free(live);
    dfp_planner_free(p);
    dfp_model_free(m);
  }
}

// Guidance (include/dfp/guidance.h): the built-ins and a user's guidance, on the
// planner and per plan, C++ and C, every architecture. Flow Planner's scenes
// carry no ego_current_state of their own: set here, as docs/guidance.md says.
TEST_CASE("with guidance: plan() and dfp_plan allocate nothing after the first plan, every architecture") {
  struct Shift : Guidance {  // a user's guidance: y + 0.1 m at every evaluation
    const char* name() const override { return "a user's guidance with a long name"; }
    bool guide(const GuidanceStep& s, float* delta) override {
      for (int k = 0; k < s.points; ++k) delta[4 * k + 1] = 0.1f;
      return true;
    }
  };
  for (const std::string name : kCases) {
    CAPTURE(name);
    auto model = model_of(name);
    const Config& c = model->config();
    Scene worst = Scene::worst_case(c);
    Scene typical = typical_scene(name, c);
    std::vector<float> ego(kEgoFeatures, 0.0f);
    ego[2] = 1, ego[4] = 8;
    if (c.arch == Arch::fp) worst.set("ego_current_state", ego, {kEgoFeatures}), typical.set("ego_current_state", ego, {kEgoFeatures});
    StopGuidance stop(2.5);
    CenterlineGuidance centre(0.5);
    StartGuidance start(5);
    Shift shift;
    Planner planner(model);
    planner.set_guidance({&centre});
    PlanOptions o;
    o.guidance = {&stop, &start, &shift};
    PhaseTimes prof;
    o.profile = &prof;
    Plan plan;
    planner.plan(worst, o, plan);  // warm-up
    const Counted counted = count([&] {
      for (int i = 0; i < 3; ++i) {
        o.seed = std::uint64_t(i);
        planner.plan(i % 2 ? typical : worst, o, plan);
      }
      planner.encode(typical, o);
      planner.denoise(o, plan);
    });
    CHECK(counted.allocs == 0);
    CHECK(counted.threads == 0);
    REQUIRE(plan.guidance.size() == 4);
    CHECK(plan.guidance[0].name == "centerline");
    CHECK(plan.guidance[3].triggered);

    // The C API: a built-in on the planner, a callback per plan.
    const std::vector<std::uint8_t>& bytes = model_bytes(name);
    char err[256] = "";
    dfp_model* m = dfp_model_load_bytes(bytes.data(), bytes.size(), name.c_str(), err, sizeof err);
    REQUIRE_MESSAGE(m, err);
    dfp_planner* p = dfp_planner_new(m, dfp_planner_default_params(), err, sizeof err);
    REQUIRE_MESSAGE(p, err);
    dfp_scene* s = dfp_scene_new_for_model(m, err, sizeof err);
    for (const auto& k : observation_keys(c.arch)) {
      const SceneArray& a = *typical.find(k.key);
      REQUIRE(dfp_scene_set(s, k.key, a.data.data(), a.shape.data(), int(a.shape.size()), err, sizeof err) == 0);
    }
    const std::int64_t ego_shape[1] = {kEgoFeatures};
    REQUIRE(dfp_scene_set(s, "ego_current_state", ego.data(), ego_shape, 1, err, sizeof err) == 0);
    dfp_guidance* builtin = dfp_guidance_new("stop:decel=2.5", err, sizeof err);
    REQUIRE_MESSAGE(builtin, err);
    auto fn = [](const dfp_guidance_step* st, float* delta, void*) {
      delta[4 * (st->points - 1)] = -0.5f;
      return 1;
    };
    dfp_guidance* user = dfp_guidance_new_callback("user", fn, nullptr, 1, err, sizeof err);
    REQUIRE_MESSAGE(user, err);
    REQUIRE(dfp_planner_set_guidance(p, &builtin, 1, err, sizeof err) == 0);
    dfp_plan_params pp = dfp_plan_default_params(m);
    pp.guidance = &user;
    pp.guidance_count = 1;
    std::vector<dfp_point> traj(std::size_t(c.future_len));
    REQUIRE_MESSAGE(dfp_plan(p, s, &pp, traj.data(), c.future_len, err, sizeof err) == c.future_len, err);
    int rc = 0, triggered = 0;
    const Counted capi = count([&] {
      for (int i = 0; i < 3; ++i) {
        pp.seed = std::uint64_t(i);
        rc |= dfp_plan(p, s, &pp, traj.data(), c.future_len, err, sizeof err) == c.future_len ? 0 : 1;
        triggered += dfp_planner_guidance_triggered(p, 1);
      }
    });
    CHECK(capi.allocs == 0);
    CHECK(capi.threads == 0);
    CHECK(rc == 0);
    CHECK(triggered == 3 * dfp_planner_denoiser_calls(p));
    dfp_guidance_free(user);
    dfp_guidance_free(builtin);
    dfp_scene_free(s);
    dfp_planner_free(p);
    dfp_model_free(m);
  }
}

TEST_CASE("plan_candidates, dfp_plan_candidates and dfp_plan_candidates_tapes allocate nothing once the candidates are "
          "sized (K = 8, seeds and tapes, with guidance), every architecture") {
  constexpr int K = 8;
  for (const std::string name : kCases) {
    CAPTURE(name);
    auto model = model_of(name);
    const Config& c = model->config();
    const Scene worst = Scene::worst_case(c);
    const Scene typical = typical_scene(name, c);
    PlannerOptions po;
    po.max_candidates = K;
    Planner planner(model, po);
    CenterlineGuidance centre(0.5);
    PlanOptions o;
    o.guidance = {&centre};
    PhaseTimes prof;
    o.profile = &prof;
    CandidateOptions co;
    co.score = [](const Plan& p, int, void*) { return double(p.ego.back().x); };
    Candidates cands;
    planner.plan_candidates(worst, K, o, cands, co);  // warm-up: the candidates' plans get their size
    const Counted counted = count([&] {
      for (int i = 0; i < 3; ++i) {
        o.seed = std::uint64_t(10 * i);
        planner.plan_candidates(i % 2 ? typical : worst, K, o, cands, co);
      }
    });
    CHECK(counted.allocs == 0);
    CHECK(counted.threads == 0);
    CHECK(cands.plans.size() == std::size_t(K));

    const std::vector<std::uint8_t>& bytes = model_bytes(name);
    char err[256] = "";
    dfp_model* m = dfp_model_load_bytes(bytes.data(), bytes.size(), name.c_str(), err, sizeof err);
    dfp_planner_params params = dfp_planner_default_params();
    params.max_candidates = K;
    dfp_planner* p = dfp_planner_new(m, params, err, sizeof err);
    dfp_scene* s = dfp_scene_new_for_model(m, err, sizeof err);
    REQUIRE_MESSAGE((m && p && s), err);
    for (const auto& k : observation_keys(c.arch)) {
      const SceneArray& a = *typical.find(k.key);
      REQUIRE(dfp_scene_set(s, k.key, a.data.data(), a.shape.data(), int(a.shape.size()), err, sizeof err) == 0);
    }
    std::vector<dfp_point> out(std::size_t(K * c.future_len));
    dfp_plan_params pp = dfp_plan_default_params(m);
    auto score = [](const dfp_point* t, int n, int, void*) { return double(t[n - 1].y); };
    REQUIRE_MESSAGE(dfp_plan_candidates(p, s, &pp, K, score, nullptr, out.data(), c.future_len, err, sizeof err) >= 0, err);
    int bad = 0;
    const Counted capi = count([&] {
      for (int i = 0; i < 3; ++i) {
        pp.seed = std::uint64_t(i);
        bad += dfp_plan_candidates(p, s, &pp, K, score, nullptr, out.data(), c.future_len, err, sizeof err) < 0;
      }
    });
    CHECK(capi.allocs == 0);
    CHECK(capi.threads == 0);
    CHECK(bad == 0);
    // K noise tapes: the golden tape, scaled per candidate.
    std::vector<NoiseTape> tapes(std::size_t(K), test::noise_tape(name));
    std::vector<dfp_noise_tape> ct(tapes.size());
    for (std::size_t i = 0; i < tapes.size(); ++i) {
      for (std::vector<float>* v : {&tapes[i].x_T, &tapes[i].eps_u, &tapes[i].eps_g, &tapes[i].eps})
        for (float& x : *v) x *= 1.0f - 0.05f * float(i);
      const NoiseTape& t = tapes[i];
      ct[i] = {t.x_T.data(), t.x_T.size(), t.eps_u.data(), t.eps_u.size(),
               t.eps_g.data(), t.eps_g.size(), t.eps.data(), t.eps.size()};
    }
    REQUIRE_MESSAGE(
        dfp_plan_candidates_tapes(p, s, &pp, K, ct.data(), score, nullptr, out.data(), c.future_len, err, sizeof err) >= 0,
        err);
    const Counted taped = count([&] {
      for (int i = 0; i < 3; ++i)
        bad += dfp_plan_candidates_tapes(p, s, &pp, K, ct.data(), score, nullptr, out.data(), c.future_len, err,
                                         sizeof err) < 0;
    });
    CHECK(taped.allocs == 0);
    CHECK(taped.threads == 0);
    CHECK(bad == 0);
    dfp_scene_free(s);
    dfp_planner_free(p);
    dfp_model_free(m);
  }
}

namespace {

// A reduced-precision model of each architecture on one of its paths: `bind`
// forces the path before the model is loaded and returns its name (empty:
// the CPU lacks it, not tested), `calls` counts the path's GEMM calls.
void reduced_plans_allocate_nothing(const char* precision, const std::function<std::string()>& bind,
                                    const std::function<std::string(const Model&)>& bound,
                                    const std::function<std::uint64_t()>& calls) {
  for (const std::string name : kCases) {
    CAPTURE(name);
    const auto& f32 = model_bytes(name);
    auto file = ModelFile::from_bytes(f32.data(), f32.size(), name);
    // The same weights in the reduced type: the file's fp32 tensors as the writer's input.
    Weights w;
    for (const TensorInfo& t : file->tensors()) w[t.name] = {t.shape, std::vector<float>(t.data, t.data + t.bytes / 4)};
    WriteOptions wo;
    wo.precision = parse_precision(precision);
    const auto reduced = build_model_file(file->config(), w, "test", nullptr, wo);
    const std::string path = bind();
    if (path.empty()) continue;
    CAPTURE(path);
    auto model = Model::from_bytes(reduced.data(), reduced.size(), name + " " + precision);
    kernels::clear_forced_bf16_path();
    kernels::clear_forced_f16_path();
    REQUIRE(bound(*model) == path);
    PlannerOptions po;
    po.bf16_emulation = po.fp16_emulation = true;
    Planner planner(model, po);
    Scene worst = Scene::worst_case(model->config());
    PlanOptions o;
    Plan plan;
    planner.plan(worst, o, plan);
    const std::uint64_t before = calls();
    auto c = count([&] {
      for (int i = 0; i < 2; ++i) {
        o.seed = std::uint64_t(i);
        planner.plan(worst, o, plan);
      }
    });
    CHECK(c.allocs == 0);
    CHECK(c.threads == 0);
    CHECK(calls() > before);
  }
}

}  // namespace

TEST_CASE("a bf16 model: plan() allocates nothing after the first plan, every architecture, every bf16 path") {
  for (kernels::Bf16Path path : {kernels::Bf16Path::avx512bf16, kernels::Bf16Path::bfdot, kernels::Bf16Path::emulated}) {
    const bool has = path == kernels::Bf16Path::avx512bf16 ? kernels::cpu_has_avx512bf16()
                     : path == kernels::Bf16Path::bfdot    ? kernels::cpu_has_arm_bf16()
                                                           : true;
    reduced_plans_allocate_nothing(
        "bf16",
        [&] {
          if (!has) return std::string();
          kernels::force_bf16_path(path);
          return std::string(kernels::bf16_path_name(path));
        },
        [](const Model& m) { return std::string(m.bf16_path()); }, [&] { return kernels::bf16_calls(path); });
  }
}

TEST_CASE("an fp16 model: plan() allocates nothing after the first plan, every architecture, every fp16 path") {
  for (kernels::F16Path path : {kernels::F16Path::fmlal, kernels::F16Path::emulated}) {
    const bool has = path == kernels::F16Path::emulated || kernels::cpu_has_fhm();
    reduced_plans_allocate_nothing(
        "fp16",
        [&] {
          if (!has) return std::string();
          kernels::force_f16_path(path);
          return std::string(kernels::f16_path_name(path));
        },
        [](const Model& m) { return std::string(m.fp16_path()); }, [&] { return kernels::f16_calls(path); });
  }
}
