// plan() allocates nothing and creates no thread once the planner is
// constructed and has planned once (the Plan's vectors get their size).
// malloc and friends, operator new (which calls malloc in libstdc++) and
// pthread_create are interposed and counted while `counting` is set.
#include <doctest/doctest.h>
#include <dlfcn.h>
#include <pthread.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "tests/common/cases.h"

namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0}, threads_created{0};
void note() {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  note();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  note();
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t al, std::size_t n) {
  note();
  return __libc_memalign(al, n);
}
void* memalign(std::size_t al, std::size_t n) {
  note();
  return __libc_memalign(al, n);
}
int posix_memalign(void** p, std::size_t al, std::size_t n) {
  note();
  *p = __libc_memalign(al, n);
  return *p ? 0 : ENOMEM;
}
int pthread_create(pthread_t* t, const pthread_attr_t* a, void* (*f)(void*), void* arg) {
  if (counting.load()) threads_created.fetch_add(1);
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
  allocations = 0;
  threads_created = 0;
  counting = true;
  f();
  counting = false;
  return {allocations.load(), threads_created.load()};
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
