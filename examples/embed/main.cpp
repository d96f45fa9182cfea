// dfp-embed: the planner inside a 10 Hz loop, as a vehicle stack runs it.
//
// Start-up loads the model, builds one Planner (its arena, caches and
// thread team), one Scene sized for the model and one Plan, and plans once
// so every buffer has its size. Then each cycle wakes at its release time
// (sleep_until on steady_clock), refreshes the scene in place from the
// "perception" arrays, plans into the same Plan, and checks the deadline.
// Nothing is allocated inside the loop: every allocation function (malloc,
// calloc, realloc, aligned_alloc, posix_memalign, memalign, valloc and
// operator new, which calls malloc) is counted to prove it (operator new
// alone in an AddressSanitizer build, whose runtime owns malloc). At the end it
// prints the deadline misses, the latency percentiles and the CPU time the
// planner's threads used outside plan() (their spin before they sleep).
//
//   dfp-embed --model model.dfp [--scene scene.npz] [--cycles 100] [--period-ms 100]
//             [--deadline-ms 100] [--threads 2] [--no-pin] [--pin-caller] [--spin-us 50]
//
// C++17, built against an installed dfp (find_package(dfp)): see CMakeLists.txt.
#include <dirent.h>
#include <fcntl.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include <dfp/error.h>
#include <dfp/planner.h>

#include "count_allocations.h"  // every allocation function, counted

namespace {

const char* kUsage =
    "usage: dfp-embed --model model.dfp [--scene scene.npz] [--cycles N] [--period-ms 100]\n"
    "                 [--deadline-ms 100] [--threads 2] [--no-pin] [--pin-caller] [--spin-us 50]\n";

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr, "dfp-embed: %s\n%s", why.c_str(), kUsage);
  std::exit(2);
}

// Strict numbers: the whole argument, within [lo, hi].
long integer(const char* flag, const char* v, long lo, long hi) {
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v, &end, 10);
  if (!*v || *end || errno == ERANGE || x < lo || x > hi)
    usage(std::string(flag) + " expects an integer in " + std::to_string(lo) + " .. " + std::to_string(hi) +
          ", got '" + v + "'");
  return x;
}
double number(const char* flag, const char* v, double lo, double hi) {
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v, &end);
  if (!*v || *end || errno == ERANGE || !(x >= lo && x <= hi))
    usage(std::string(flag) + " expects a number in " + std::to_string(lo) + " .. " + std::to_string(hi) + ", got '" +
          v + "'");
  return x;
}

double percentile(const std::vector<double>& sorted, double p) {
  const double pos = p / 100.0 * double(sorted.size() - 1);
  const std::size_t i = std::size_t(pos);
  return i + 1 >= sorted.size() ? sorted.back() : sorted[i] + (pos - double(i)) * (sorted[i + 1] - sorted[i]);
}

// The CPU clocks of the planner's own threads: every thread of this process
// but the calling one, found in /proc/self/task once they exist. A thread's
// CPU clock is exact also while it runs on another CPU (the process clock
// would count a running thread's time only at the next scheduler tick).
// Their sleeps are their voluntary context switches (/proc/self/task/<tid>/status,
// re-read through a descriptor opened once: no allocation in the loop).
struct PlannerThreads {
  std::vector<clockid_t> clocks;
  std::vector<int> status;  // file descriptors
};

PlannerThreads planner_threads() {
  PlannerThreads t;
  DIR* dir = opendir("/proc/self/task");
  if (!dir) return t;
  const long self = syscall(SYS_gettid);
  while (const dirent* e = readdir(dir)) {
    const long tid = std::strtol(e->d_name, nullptr, 10);
    if (tid <= 0 || tid == self) continue;
    // glibc's pthread_getcpuclockid for a thread id: (~tid << 3) | CPUCLOCK_PERTHREAD | CPUCLOCK_SCHED.
    t.clocks.push_back(clockid_t((~static_cast<unsigned>(tid) << 3) | 4u | 2u));
    const std::string path = "/proc/self/task/" + std::to_string(tid) + "/status";
    t.status.push_back(open(path.c_str(), O_RDONLY));
  }
  closedir(dir);
  return t;
}

double cpu_ms(const PlannerThreads& t) {
  double ms = 0;
  for (clockid_t c : t.clocks) {
    timespec ts{};
    if (clock_gettime(c, &ts) == 0) ms += double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
  }
  return ms;
}

long sleeps(const PlannerThreads& t) {
  long n = 0;
  for (int fd : t.status) {
    char buf[4096];
    const ssize_t got = fd < 0 ? -1 : pread(fd, buf, sizeof buf - 1, 0);
    if (got <= 0) continue;
    buf[got] = '\0';
    const char* at = std::strstr(buf, "\nvoluntary_ctxt_switches:");
    if (at) n += std::strtol(at + std::strlen("\nvoluntary_ctxt_switches:"), nullptr, 10);
  }
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_path, scene_path;
  long cycles = 100;
  double period_ms = 100, deadline_ms = -1;
  dfp::PlannerOptions po;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    if (a == "--model") model_path = value();
    else if (a == "--scene") scene_path = value();
    else if (a == "--cycles") cycles = integer("--cycles", value(), 1, 10000000);
    else if (a == "--period-ms") period_ms = number("--period-ms", value(), 0.001, 3600e3);
    else if (a == "--deadline-ms") deadline_ms = number("--deadline-ms", value(), 0.001, 3600e3);
    else if (a == "--threads") po.threads = int(integer("--threads", value(), 1, 64));
    else if (a == "--spin-us") po.spin_us = int(integer("--spin-us", value(), 0, 1000000));
    else if (a == "--no-pin") po.pin = false;
    else if (a == "--pin-caller") po.pin_caller = true;
    else usage("unknown argument '" + a + "'");
  }
  if (model_path.empty()) usage("missing --model");
  if (deadline_ms <= 0) deadline_ms = period_ms;  // ready before the next cycle

  try {
    // ---- start-up: everything that allocates ----
    auto model = dfp::Model::load(model_path);
    const dfp::Config& c = model->config();
    // What perception delivers each cycle; here a fixed scene, moved a little.
    const dfp::Scene source = scene_path.empty() ? dfp::Scene::worst_case(c) : dfp::Scene::from_npz(scene_path, c);
    std::vector<const char*> keys;
    std::vector<std::vector<float>> perception;
    std::vector<std::vector<std::int64_t>> shapes;
    for (const auto& [key, array] : source.arrays()) {
      keys.push_back(key.c_str());
      perception.push_back(array.data);
      shapes.push_back(array.shape);
    }
    dfp::Scene scene(c);  // storage for every key the model reads
    dfp::Planner planner(model, po);
    dfp::PlanOptions options;
    dfp::Plan plan;
    auto refresh = [&](long cycle) {
      for (std::size_t k = 0; k < keys.size(); ++k) {
        // A real stack copies its perception output here, into the same buffers.
        if (std::strcmp(keys[k], "ego_current_state") == 0) perception[k][0] = 0.001f * float(cycle % 100);
        scene.set(keys[k], perception[k].data(), perception[k].size(), shapes[k].data(), shapes[k].size());
      }
    };
    refresh(0);
    planner.plan(scene, options, plan);  // sizes every buffer of `plan`
    std::vector<double> latency_ms(std::size_t(cycles), 0.0), wake_late_ms(std::size_t(cycles), 0.0);
    long misses = 0;
    const PlannerThreads workers = planner_threads();
    double cpu_between = 0;  // the planner's threads' CPU time outside plan()
    long sleeps_in_plans = 0;

    // ---- the loop: no allocation from here ----
    using Clock = std::chrono::steady_clock;
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(period_ms));
    const auto deadline =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(deadline_ms));
    count_allocations::counting.store(true);
    const auto start = Clock::now() + period;
    double returned = cpu_ms(workers);
    for (long k = 0; k < cycles; ++k) {
      const auto release = start + k * period;
      std::this_thread::sleep_until(release);
      const auto t0 = Clock::now();
      cpu_between += cpu_ms(workers) - returned;
      const long s0 = sleeps(workers);
      refresh(k + 1);
      planner.plan(scene, options, plan);
      const auto t1 = Clock::now();
      returned = cpu_ms(workers);
      sleeps_in_plans += sleeps(workers) - s0;
      latency_ms[std::size_t(k)] = std::chrono::duration<double, std::milli>(t1 - t0).count();
      wake_late_ms[std::size_t(k)] = std::chrono::duration<double, std::milli>(t0 - release).count();
      if (t1 > release + deadline) ++misses;
      // ... hand plan.ego to the controller ...
    }
    std::this_thread::sleep_until(start + cycles * period);  // the last cycle's idle part
    cpu_between += cpu_ms(workers) - returned;
    const double loop_s = std::chrono::duration<double>(Clock::now() - start).count();
    count_allocations::counting.store(false);
    const long allocations = count_allocations::calls.load();
    // A planner with no plan to run: its threads sleep.
    const double idle0 = cpu_ms(workers);
    std::this_thread::sleep_for(std::chrono::seconds(1));
    const double idle_ms = cpu_ms(workers) - idle0;

    // ---- report ----
    std::sort(latency_ms.begin(), latency_ms.end());
    std::sort(wake_late_ms.begin(), wake_late_ms.end());
    std::string pinning;
    for (int cpu : planner.cores()) {
      if (!pinning.empty()) pinning += ',';
      pinning += cpu < 0 ? std::string("-") : std::to_string(cpu);
    }
    std::printf("dfp-embed: %s, %d threads (CPUs %s), %s path, spin %d us\n", c.signature().c_str(), planner.threads(),
                pinning.empty() ? "not pinned" : pinning.c_str(), planner.isa(), po.spin_us);
    std::printf("%ld cycles at %.4g ms, deadline %.4g ms: %ld deadline misses\n", cycles, period_ms, deadline_ms,
                misses);
    std::printf("latency [ms]: min %.3f  p50 %.3f  p90 %.3f  p99 %.3f  max %.3f\n", latency_ms.front(),
                percentile(latency_ms, 50), percentile(latency_ms, 90), percentile(latency_ms, 99), latency_ms.back());
    std::printf("wake-up lateness [ms]: p50 %.3f  max %.3f\n", percentile(wake_late_ms, 50), wake_late_ms.back());
    std::printf("planner threads' CPU time outside plan(): %.3f ms per second of the loop (%.1f us per cycle); "
                "with no plan: %.3f ms in 1 s\n",
                cpu_between / loop_s, cpu_between * 1e3 / double(cycles), idle_ms);
    std::printf("planner threads' sleeps inside plan(): %.2f per plan\n", double(sleeps_in_plans) / double(cycles));
    std::printf("heap allocations inside the loop: %ld (counted: %s)\n", allocations, count_allocations::kCounted);
    std::printf("last plan: %zu points, end (%.2f, %.2f) m\n", plan.ego.size(), double(plan.ego.back().x),
                double(plan.ego.back().y));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dfp-embed: %s\n", e.what());
    return 1;
  }
}
