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
#include <string_view>
#include <thread>
#include <vector>

#include "tests/common/cases.h"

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

TEST_CASE("plan() allocates nothing and creates no thread after the first plan") {
  for (const char* name : {"dfp_small", "dp_small"}) {
    CAPTURE(name);
    auto model = test::load_case(name);
    Planner planner(model);  // 2 threads, pinned when the CPUs allow
    Scene worst = Scene::worst_case(model->config());
    Scene typical = Scene::from_npz(test::data(std::string(name) + "/scene_2.npz"), model->config());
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
      o.cfg_weight = 0.0f;  // unguided only
      planner.plan(worst, o, plan);
      o.cfg_weight = 1.0f;  // guided only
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

TEST_CASE("a scene refreshed in place every cycle: set() and plan() allocate nothing") {
  for (const char* name : {"dfp_small", "dp_small"}) {
    CAPTURE(name);
    auto model = test::load_case(name);
    const Config& c = model->config();
    // Two sources the loop alternates between, as perception would refresh
    // the arrays: the worst case and a golden scene, perturbed per cycle.
    const Scene worst = Scene::worst_case(c);
    const Scene typical = Scene::from_npz(test::data(std::string(name) + "/scene_2.npz"), c);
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
        if (std::string_view(k.key) == "ego_current_state") buf[0] += 0.01f * float(cycle);  // the ego moves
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
    // The scene really changed: the last plan (worst case, the ego moved) differs from the first.
    CHECK(plan.ego.size() == first.ego.size());
    CHECK(plan.ego_norm != first.ego_norm);
    // A sized scene's key counts as missing until it is set.
    CHECK_THROWS_WITH_AS(planner.plan(Scene(c)), "scene: missing key 'ego_current_state' (expected shape [10])", Error);
  }
}
