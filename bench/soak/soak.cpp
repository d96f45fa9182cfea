// dfp-soak: plans continuously and checks that nothing drifts — resident
// memory must not grow and the p99 latency of the last tenth of the plans
// must stay within a bound of the first tenth's. Exit 0 = pass, 1 = fail.
//
// Each plan varies the seed and alternates the worst-case scene (every slot
// valid) with a perturbed copy (positions and speeds moved, headings kept
// unit), reusing one Plan. Resident memory is read from /proc/self/statm
// (without allocating) after the warm-up, at every tenth and at the end.
//
// A leak is growth that goes on; a one-time step is not one. The warm-up
// runs the measured loop's own code (the clock, the sampling) so that its
// code pages are mapped before the baseline: the first call of a library
// function maps its text page and, with the kernel's fault-around, up to 15
// cached neighbours at once (the likely cause of a 9-page step right after
// the warm-up on one host kind and not another; docs/reliability.md). The
// memory check then compares
// the end and every later sample with the first tenth's sample; what the
// first tenth added is reported as the step and fails only past its own,
// looser bound.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "bench/soak/memory_check.h"
#include "kernels/kernels.h"
#include <dfp/error.h>
#include <dfp/planner.h>
#include <dfp/realtime.h>
#include "tools/common/cli.h"
#include "tools/common/stats.h"

namespace {

const char* kUsage = R"(usage: dfp-soak --model model.dfp [options]
  --plans N          plans after the warm-up (default 100000)
  --warmup W         plans before the first memory sample (default 1000; --quick 500)
  --max-seconds S    stop after S seconds of measured plans (default none; --quick 25)
  --p99-bound R      fail if p99(last tenth) > R * p99(first tenth) (default 1.05; --quick 2)
  --rss-tolerance P  fail if resident memory grew by more than P pages after the first
                     tenth (growth that goes on: a leak; default 8)
  --step-tolerance P fail if the first tenth added more than P pages (a one-time step,
                     reported; default 256 = 1 MiB with 4 KiB pages)
  --threads T        planner threads (default 2)
  --mlock            lock all memory first (dfp::lock_memory; needs RLIMIT_MEMLOCK or CAP_IPC_LOCK)
  --quick            the CI run on a tiny model: ~25 s, a looser latency bound (shared CI
                     machines are noisy), the same strict memory check
  --json out.json    write the summary as JSON
DFP_ISA=<path> forces an ISA path (a name this CPU lacks is refused with the list of those it has).
)";

// Resident pages (the second field of /proc/self/statm), read into a stack
// buffer so that sampling allocates nothing. One copy (noinline): the
// warm-up runs the same code the measured samples do.
[[gnu::noinline]] long resident_pages() {
  const int fd = ::open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return -1;
  char buf[128];
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return -1;
  buf[n] = 0;
  char* end = nullptr;
  std::strtol(buf, &end, 10);  // size
  return std::strtol(end, nullptr, 10);
}

// The worst case with every valid row moved: positions by up to 0.5 m,
// agents' speeds by up to 10 %. Headings stay unit vectors.
dfp::Scene perturbed(const dfp::Scene& s) {
  std::uint64_t st = 0x5EEDull;
  auto uni = [&st]() {  // xorshift64, [-1, 1)
    st ^= st << 13, st ^= st >> 7, st ^= st << 17;
    return double(st >> 11) * (2.0 / 9007199254740992.0) - 1.0;
  };
  dfp::Scene out = s;
  for (const auto& [key, a] : s.arrays()) {
    if (key == "lanes_speed_limit" || key == "lanes_has_speed_limit" || key == "ego_current_state") continue;
    const std::size_t nf = std::size_t(a.shape.back());
    std::vector<float> d = a.data;
    for (std::size_t r = 0; r * nf < d.size(); ++r) {
      float* f = &d[r * nf];
      if (std::all_of(f, f + nf, [](float v) { return v == 0.0f; })) continue;  // padding
      f[0] += float(0.5 * uni()), f[1] += float(0.5 * uni());
      if (key == "neighbor_agents_past") {
        const float k = float(1.0 + 0.1 * uni());
        f[4] *= k, f[5] *= k;
      }
    }
    out.set(key, d, a.shape);
  }
  return out;
}

// The tools' one percentile (tools/common/stats.h).
double percentile(std::vector<double> v, double p) { return dfp::stats::percentile_of(std::move(v), p); }

}  // namespace

int main(int argc, char** argv) {
  try {
    dfp::cli::Args a(argc, argv, {"help", "quick", "mlock"});
    if (a.has("help") || argc == 1) {
      std::cout << kUsage;
      return a.has("help") ? 0 : 2;
    }
    a.only({"help", "model", "plans", "warmup", "max-seconds", "p99-bound", "rss-tolerance", "step-tolerance",
            "threads", "mlock", "quick", "json"});
    if (!a.has("model")) throw std::invalid_argument("missing --model");
    const bool quick = a.has("quick");
    const long plans = a.integer("plans", 100000, 10, 10000000);  // at least 10: the checks compare tenths
    const long warmup = a.integer("warmup", quick ? 500 : 1000, 0, 10000000);
    const double max_seconds = a.number("max-seconds", quick ? 25.0 : 0.0, 0, 1e7);
    const double p99_bound = a.number("p99-bound", quick ? 2.0 : 1.05, 1, 1000);
    const long rss_tolerance = a.integer("rss-tolerance", 8, 0, 1000000);
    const long step_tolerance = a.integer("step-tolerance", 256, 0, 1000000);

    if (a.has("mlock")) {
      dfp::lock_memory();  // before the model and the planner map anything
      std::printf("memory locked (mlockall MCL_CURRENT | MCL_FUTURE)\n");
    }
    auto model = dfp::Model::load(a.get("model"));
    const dfp::Config& c = model->config();
    dfp::PlannerOptions po;
    po.threads = int(a.integer("threads", 2, 1, 64));
    dfp::Planner planner(model, po);
    const dfp::Scene scenes[2] = {dfp::Scene::worst_case(c), perturbed(dfp::Scene::worst_case(c))};
    for (const auto& s : scenes) s.validate(c);

    std::printf("dfp-soak: %s %s, %d threads, %s path; %ld warm-up plans, then %ld%s\n", dfp::arch_name(c.arch),
                c.signature().c_str(), planner.threads(), dfp::kernels::isa_name(dfp::kernels::active_isa()), warmup,
                plans, max_seconds > 0 ? (" (at most " + std::to_string(int(max_seconds)) + " s)").c_str() : "");
    std::fflush(stdout);

    // Everything the loop touches exists before the first memory sample.
    std::vector<double> ms(std::size_t(plans), 0.0);
    long rss[11] = {};
    dfp::Plan out;
    dfp::PlanOptions opt;
    // The measured loop, run first as the warm-up (seeds from 1000000, its
    // samples discarded) so that every code path it takes has run before the
    // baseline is read; returns the plans it made.
    // noinline: one copy of the loop for both calls, so the measured one runs
    // no instruction the warm-up did not.
    auto run = [&](long count, double limit_s, std::uint64_t seed0, double* times, long* rss_at,
                   int* samples) __attribute__((noinline)) {
      long n = 0;
      const auto start = std::chrono::steady_clock::now();
      for (; n < count; ++n) {
        opt.seed = seed0 + std::uint64_t(n);
        const auto t0 = std::chrono::steady_clock::now();
        planner.plan(scenes[n % 2], opt, out);
        const auto t1 = std::chrono::steady_clock::now();
        times[n] = std::chrono::duration<double, std::milli>(t1 - t0).count();
        // Ten memory samples: at every tenth of the plans, or of the time limit.
        const double elapsed = std::chrono::duration<double>(t1 - start).count();
        const bool tenth_done = limit_s > 0 ? elapsed >= limit_s * (*samples + 1) / 10
                                            : (n + 1) % std::max(1L, count / 10) == 0;
        if (tenth_done && *samples < 10) rss_at[(*samples)++] = resident_pages();
        if (limit_s > 0 && elapsed > limit_s) return n + 1;
      }
      return n;
    };
    {
      std::vector<double> warm_ms(std::size_t(std::max(1L, warmup)));
      long warm_rss[11] = {};
      int warm_samples = 0;
      run(warmup, 0.0, 1000000, warm_ms.data(), warm_rss, &warm_samples);
    }
    const long page = sysconf(_SC_PAGESIZE);
    const long rss0 = resident_pages();
    int samples = 0;
    const auto start = std::chrono::steady_clock::now();
    const long n = run(plans, max_seconds, 0, ms.data(), rss, &samples);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const long rss1 = resident_pages();
    if (n < 10) throw dfp::Error("only " + std::to_string(n) + " plans in " + std::to_string(max_seconds) +
                                 " s: too few to compare tenths (raise --max-seconds)");

    ms.resize(std::size_t(n));
    const std::size_t tenth = std::size_t(n) / 10;
    const std::vector<double> first(ms.begin(), ms.begin() + std::ptrdiff_t(tenth));
    const std::vector<double> last(ms.end() - std::ptrdiff_t(tenth), ms.end());
    const double p99_first = percentile(first, 99), p99_last = percentile(last, 99);
    const double ratio = p99_last / p99_first;
    // The first tenth's sample is the baseline of the leak check; what the
    // first tenth added over the warm-up is the one-time step.
    const dfp::soak::MemoryVerdict mv = dfp::soak::memory_verdict(rss0, rss, samples, rss1, rss_tolerance, step_tolerance);
    const long base = mv.base, step = mv.step, growth = mv.growth, peak = mv.base + mv.peak;

    std::printf("plans %ld in %.1f s (%.0f per s)\n", n, seconds, double(n) / seconds);
    std::printf("latency [ms]: all p50 %.3f p99 %.3f max %.3f | first tenth p50 %.3f p99 %.3f | last tenth p50 %.3f "
                "p99 %.3f\n",
                percentile(ms, 50), percentile(ms, 99), *std::max_element(ms.begin(), ms.end()), percentile(first, 50),
                p99_first, percentile(last, 50), p99_last);
    std::printf("resident memory [KiB]: after warm-up %ld, after the first tenth %ld, at the end %ld, peak after the "
                "first tenth %ld; one-time step %ld pages (%ld KiB), growth after the first tenth %ld pages (%ld KiB)\n",
                rss0 * page / 1024, base * page / 1024, rss1 * page / 1024, peak * page / 1024, step,
                step * page / 1024, growth, growth * page / 1024);
    std::printf("resident pages at each tenth:");
    for (int k = 0; k < samples; ++k) std::printf(" %ld", rss[k]);
    std::printf("\n");

    const bool leak_ok = !mv.grows, step_ok = !mv.step_large, rss_ok = mv.ok();
    const bool latency_ok = ratio <= p99_bound;
    std::printf("memory: %s (after the first tenth: growth %ld pages, peak +%ld, tolerance %ld%s; one-time step "
                "%ld pages, tolerance %ld%s)\n",
                rss_ok ? "ok" : "FAIL", growth, peak - base, rss_tolerance, leak_ok ? "" : ": GROWS",
                step, step_tolerance, step_ok ? "" : ": TOO LARGE");
    std::printf("latency: %s (p99 last / first tenth = %.3f, bound %.2f%s)\n", latency_ok ? "ok" : "FAIL", ratio,
                p99_bound, quick ? ", the loose --quick bound for noisy CI machines" : "");
    if (a.has("json")) {
      nlohmann::json j = {{"signature", c.signature()},
                          {"threads", planner.threads()},
                          {"isa", dfp::kernels::isa_name(dfp::kernels::active_isa())},
                          {"plans", n},
                          {"seconds", seconds},
                          {"p50_ms", percentile(ms, 50)},
                          {"p99_ms", percentile(ms, 99)},
                          {"p99_first_tenth_ms", p99_first},
                          {"p99_last_tenth_ms", p99_last},
                          {"p99_ratio", ratio},
                          {"p99_bound", p99_bound},
                          {"rss_after_warmup_pages", rss0},
                          {"rss_first_tenth_pages", base},
                          {"rss_end_pages", rss1},
                          {"rss_peak_pages", peak},
                          {"rss_samples_pages", std::vector<long>(rss, rss + samples)},
                          {"rss_step_pages", step},
                          {"rss_growth_pages", growth},
                          {"rss_tolerance_pages", rss_tolerance},
                          {"rss_step_tolerance_pages", step_tolerance},
                          {"pass", rss_ok && latency_ok}};
      std::ofstream f(a.get("json"));
      f << j.dump(1) << "\n";
      if (!f) throw dfp::Error(a.get("json") + ": write failed");
    }
    std::printf("dfp-soak: %s\n", rss_ok && latency_ok ? "PASS" : "FAIL");
    return rss_ok && latency_ok ? 0 : 1;
  } catch (const std::invalid_argument& e) {
    std::cerr << "dfp-soak: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "dfp-soak: " << e.what() << "\n";
    return 1;
  }
}
