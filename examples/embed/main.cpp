// dfp-embed: the planner inside a 10 Hz loop, as a vehicle stack runs it.
//
// Start-up loads the model, builds one Planner (its arena, caches and
// pinned thread team) and one Plan, and plans once so every buffer has its
// size. Then each cycle wakes at its release time (sleep_until on
// steady_clock), plans into the same Plan, and checks the deadline. Nothing
// is allocated inside the loop: operator new is counted to prove it. At the
// end it prints the deadline misses and the latency percentiles.
//
//   dfp-embed --model model.dfp [--scene scene.npz] [--cycles 100] [--period-ms 100]
//             [--deadline-ms 100] [--threads 2] [--no-pin]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include "kernels/kernels.h"
#include "model/io/error.h"
#include "runtime/planner.h"

// ---- allocation counter ----------------------------------------------------
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void* counted(std::size_t n, std::size_t align) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (n == 0) n = 1;
  void* p = align <= alignof(std::max_align_t) ? std::malloc(n) : std::aligned_alloc(align, (n + align - 1) / align * align);
  if (!p) throw std::bad_alloc();
  return p;
}
}  // namespace

void* operator new(std::size_t n) { return counted(n, 0); }
void* operator new[](std::size_t n) { return counted(n, 0); }
void* operator new(std::size_t n, std::align_val_t a) { return counted(n, std::size_t(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted(n, std::size_t(a)); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

const char* kUsage =
    "usage: dfp-embed --model model.dfp [--scene scene.npz] [--cycles N] [--period-ms 100]\n"
    "                 [--deadline-ms 100] [--threads 2] [--no-pin]\n";

double percentile(const std::vector<double>& sorted, double p) {
  const double pos = p / 100.0 * double(sorted.size() - 1);
  const std::size_t i = std::size_t(pos);
  return i + 1 >= sorted.size() ? sorted.back() : sorted[i] + (pos - double(i)) * (sorted[i + 1] - sorted[i]);
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_path, scene_path;
  long cycles = 100;
  double period_ms = 100, deadline_ms = -1;
  dfp::PlannerOptions po;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "dfp-embed: %s needs a value\n%s", a.c_str(), kUsage);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--model") model_path = value();
    else if (a == "--scene") scene_path = value();
    else if (a == "--cycles") cycles = std::atol(value().c_str());
    else if (a == "--period-ms") period_ms = std::atof(value().c_str());
    else if (a == "--deadline-ms") deadline_ms = std::atof(value().c_str());
    else if (a == "--threads") po.threads = std::atoi(value().c_str());
    else if (a == "--no-pin") po.pin = false;
    else {
      std::fprintf(stderr, "dfp-embed: unknown argument '%s'\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  if (model_path.empty() || cycles < 1 || period_ms <= 0) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  if (deadline_ms <= 0) deadline_ms = period_ms;  // ready before the next cycle

  try {
    // ---- start-up: everything that allocates ----
    auto model = dfp::Model::load(model_path);
    const dfp::Scene scene =
        scene_path.empty() ? dfp::Scene::worst_case(model->config()) : dfp::Scene::from_npz(scene_path, model->config());
    dfp::Planner planner(model, po);  // construct on the thread that plans (member 0 of its team)
    dfp::PlanOptions options;
    dfp::Plan plan;
    planner.plan(scene, options, plan);  // sizes every buffer of `plan`
    std::vector<double> latency_ms(std::size_t(cycles), 0.0), wake_late_ms(std::size_t(cycles), 0.0);
    long misses = 0;

    // ---- the loop: no allocation from here ----
    using Clock = std::chrono::steady_clock;
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(period_ms));
    const auto deadline =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(deadline_ms));
    g_counting.store(true);
    const auto start = Clock::now() + period;
    for (long k = 0; k < cycles; ++k) {
      const auto release = start + k * period;
      std::this_thread::sleep_until(release);
      const auto t0 = Clock::now();
      // A real stack would refresh `scene` from perception here, in place.
      planner.plan(scene, options, plan);
      const auto t1 = Clock::now();
      latency_ms[std::size_t(k)] = std::chrono::duration<double, std::milli>(t1 - t0).count();
      wake_late_ms[std::size_t(k)] = std::chrono::duration<double, std::milli>(t0 - release).count();
      if (t1 > release + deadline) ++misses;
      // ... hand plan.ego to the controller ...
    }
    g_counting.store(false);
    const long allocations = g_allocations.load();

    // ---- report ----
    std::sort(latency_ms.begin(), latency_ms.end());
    std::sort(wake_late_ms.begin(), wake_late_ms.end());
    std::printf("dfp-embed: %s, %d threads (%s), %s path\n", model->config().signature().c_str(), planner.threads(),
                planner.cores().empty() ? "not pinned" : "pinned", dfp::kernels::isa_name(dfp::kernels::active_isa()));
    std::printf("%ld cycles at %.4g ms, deadline %.4g ms: %ld deadline misses\n", cycles, period_ms, deadline_ms,
                misses);
    std::printf("latency [ms]: min %.3f  p50 %.3f  p90 %.3f  p99 %.3f  max %.3f\n", latency_ms.front(),
                percentile(latency_ms, 50), percentile(latency_ms, 90), percentile(latency_ms, 99), latency_ms.back());
    std::printf("wake-up lateness [ms]: p50 %.3f  max %.3f\n", percentile(wake_late_ms, 50), wake_late_ms.back());
    std::printf("heap allocations inside the loop: %ld\n", allocations);
    std::printf("last plan: %zu points, end (%.2f, %.2f) m\n", plan.ego.size(), double(plan.ego.back().x),
                double(plan.ego.back().y));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dfp-embed: %s\n", e.what());
    return 1;
  }
}
