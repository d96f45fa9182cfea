// dfp-bench's library: the one percentile, the phases list, the report
// formats, and the regression gate (its statistics, the block resampling,
// the parsing of thresholds and --gate), all on synthetic samples, and the
// FMA-peak probe's pinning: no planner runs here and nothing is timed.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include <pthread.h>
#include <sched.h>
#include <sys/wait.h>

#include <thread>
#include <vector>

#include "bench/kernels/fma-peak-probes.h"
#include "kernels/bf16.h"
#include "bench/soak/memory_check.h"
#include <dfp/error.h>
#include "tools/common/plan_json.h"
#include "tools/common/stats.h"
#include "tools/dfp-bench/bench_lib.h"
#include "tools/dfp-bench/gate.h"

namespace bench = dfp::bench;

namespace {

// A fixed-seed generator, so every run of the test sees the same data.
struct Rng {
  std::uint64_t s;
  explicit Rng(std::uint64_t seed) : s(seed * 0x9E3779B97F4A7C15ull + 1) {}
  double uni() {
    s ^= s << 13, s ^= s >> 7, s ^= s << 17;
    return (double(s >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  }
  double normal() { return std::sqrt(-2 * std::log(uni())) * std::cos(6.283185307179586 * uni()); }
};

// Latency-like samples: a floor plus a right-skewed (log-normal) jitter.
std::vector<double> latencies(std::size_t n, double scale, std::uint64_t seed) {
  Rng r(seed);
  std::vector<double> v;
  for (std::size_t i = 0; i < n; ++i) v.push_back(scale * (10.0 + std::exp(0.5 * r.normal())));
  return v;
}

bench::Report report(double scale, std::uint64_t seed, std::size_t n = 300) {
  bench::Report r;
  r.meta.commit = "0123abcd";
  r.meta.signature = "dfp-D64-test";
  r.meta.architecture = "dfp";
  r.meta.cpu = "Test CPU, 2 cores";  // a comma: CSV must quote it
  r.meta.isa = "avx2";
  r.meta.threads = 2;
  r.meta.pinning = "pinned to CPUs 0,1";
  r.meta.date = "2026-12-12T08:00:00Z";
  r.meta.runs = long(n);
  r.meta.warmup = 10;
  r.meta.steps = 10;
  r.meta.deadline_ms = 11.5 * scale;
  for (const char* name : {"worst-case", "typical.npz"}) {
    bench::SceneRun s;
    s.name = name;
    std::uint64_t k = seed * 100;
    for (const auto& p : bench::kPhaseInfo) s.phases.push_back({p.name, latencies(p.per_call ? 11 * n : n, scale, ++k)});
    s.deadline_misses = bench::count_misses(s, r.meta.deadline_ms);
    r.scenes.push_back(std::move(s));
  }
  return r;
}

// The plan latency of a shared machine, as an interleaved A/B run sees it:
// per round a machine speed that drifts (a random walk, and a 15 % step
// half-way, as when another build starts), per plan log-normal jitter and
// now and then a time slice lost to another process (+4 ms). Base and head
// alternate one block each per round (ABBA), so both see the same drift.
struct Machine {
  std::uint64_t seed;
  long rounds = 20, block = 10;
  double floor_ms = 20;
  double spike_p = 0.02;
  double drift = 0.03;  // per round, log scale
  double step = 1.15;   // the second half's speed
};

// head_change(v, rng): what the head does differently to a plan of `v` ms.
template <class F>
std::pair<bench::Report, bench::Report> interleaved(const Machine& m, F head_change) {
  Rng rng(m.seed);
  bench::Report side[2];
  for (int s = 0; s < 2; ++s) {
    side[s] = report(1.0, m.seed, 1);
    side[s].scenes.resize(1);
    side[s].scenes[0].phases.clear();
    side[s].scenes[0].phases.push_back({"plan", {}});
    side[s].meta.interleave_id = "test-" + std::to_string(m.seed);
    side[s].meta.interleave_side = s ? "head" : "base";
    side[s].meta.deadline_ms = 0;
  }
  double level = 1;
  for (long r = 0; r < m.rounds; ++r) {
    level *= std::exp(m.drift * rng.normal());
    const double step = r >= m.rounds / 2 ? m.step : 1.0;
    for (int k = 0; k < 2; ++k) {
      const int s = (r % 2 == 0) == (k == 0) ? 0 : 1;
      auto& samples = side[s].scenes[0].phases[0].samples_ms;
      for (long i = 0; i < m.block; ++i) {
        double v = m.floor_ms * level * step * (1 + 0.03 * std::exp(0.7 * rng.normal()));
        if (rng.uni() < m.spike_p) v += 4;
        samples.push_back(s ? head_change(v, rng) : v);
      }
      side[s].scenes[0].blocks.push_back(m.block);
    }
  }
  return {side[0], side[1]};
}

std::pair<bench::Report, bench::Report> interleaved_aa(const Machine& m) {
  return interleaved(m, [](double v, Rng&) { return v; });
}

const bench::Check& check(const bench::Comparison& c, const std::string& phase, const std::string& stat) {
  for (const auto& k : c.checks)
    if (k.phase == phase && k.stat.name == stat) return k;
  FAIL("no check " << phase << " " << stat);
  throw std::logic_error("unreachable");
}

}  // namespace

// ---- the one percentile ------------------------------------------------------

TEST_CASE("stats: percentiles interpolate between order statistics; the summary") {
  const std::vector<double> v = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  CHECK(dfp::stats::percentile(v, 0) == 1);
  CHECK(dfp::stats::percentile(v, 100) == 10);
  CHECK(dfp::stats::percentile(v, 50) == doctest::Approx(5.5));
  CHECK(dfp::stats::percentile(v, 90) == doctest::Approx(9.1));
  CHECK(dfp::stats::percentile(v, 99) == doctest::Approx(9.91));
  CHECK(dfp::stats::percentile_of({10, 1, 5}, 50) == 5);
  CHECK(dfp::stats::percentile({}, 50) == 0);
  const bench::Stats s = dfp::stats::summarize({4, 1, 3, 2});
  CHECK(s.n == 4);
  CHECK(s.min == 1);
  CHECK(s.max == 4);
  CHECK(s.p50 == doctest::Approx(2.5));
  CHECK(s.mean == doctest::Approx(2.5));
  CHECK(s.stddev == doctest::Approx(std::sqrt(5.0 / 3.0)));  // sample standard deviation
  CHECK(dfp::stats::summarize({}).n == 0);
}

// ---- the phases list -------------------------------------------------------

// Every line of include/dfp/phases.inc, expanded here once more, must reach
// the report under its name with the value of its PhaseTimes field: a
// phase added to the list is covered by this test without editing it.
TEST_CASE("bench: every phase of include/dfp/phases.inc reaches the recorder, JSON, CSV, table and picture") {
  dfp::PhaseTimes t;
  double value = 1;
  std::vector<std::pair<std::string, double>> expected = {{"plan", 100.0}};
  t.calls = 3;
#define DFP_PLAN_PHASE(name, what) \
  t.name = value;                  \
  expected.push_back({#name, value++});
#define DFP_CALL_PHASE(name, what)                  \
  for (int i = 0; i < 3; ++i) t.name[i] = value;    \
  expected.push_back({#name, value});               \
  expected.push_back({#name "_sum", 3 * value++});
#include <dfp/phases.inc>
  REQUIRE(expected.size() == std::size(bench::kPhases));
  for (std::size_t i = 0; i < expected.size(); ++i) {
    CHECK(expected[i].first == bench::kPhases[i]);
    CHECK(expected[i].first == bench::kPhaseInfo[i].name);
  }

  bench::Recorder rec("s", 1, 3);
  rec.add(t, 100.0);
  bench::Report r;
  r.meta.signature = "dfp-test";
  r.scenes.push_back(rec.finish(0));
  const nlohmann::json j = bench::to_json(r);
  const std::string csv = bench::to_csv(r), table = bench::table(r), svg = bench::latency_svg(r);
  for (const auto& [name, v] : expected) {
    CAPTURE(name);
    const bench::Phase* p = r.scenes[0].find(name);
    REQUIRE(p);
    CHECK(p->samples_ms.back() == v);
    CHECK(j.at("phases").at(name).at("p50_ms").get<double>() == v);
    CHECK(csv.find("\ns," + name + ",") != std::string::npos);
    CHECK(table.find("  " + name + " ") != std::string::npos);
    CHECK(svg.find("id=\"phase-" + name + "\"") != std::string::npos);
    CHECK(bench::known_phase(name));
  }
  const nlohmann::json timing = dfp::tools::timing_json(t);  // dfp-plan --json and dfp-batch
  for (const auto& [name, v] : expected)
    if (name != "plan" && name != "denoiser") CHECK_MESSAGE(timing.at(name).get<double>() == v, name);
  CHECK(r.scenes[0].find("denoiser")->samples_ms.size() == 3);  // one per call
  CHECK(bench::phase_list().rfind("plan, normalise, ", 0) == 0);
}

TEST_CASE("bench: the recorder counts deadline misses") {
  bench::Recorder rec("s", 2, 3);
  dfp::PhaseTimes t;
  t.calls = 3;
  rec.add(t, 4.0);
  rec.add(t, 6.0);
  const bench::SceneRun r = rec.finish(5.0);
  CHECK(r.find("plan")->samples_ms == std::vector<double>{4.0, 6.0});
  CHECK(r.deadline_misses == 1);
  CHECK(bench::Recorder("s", 1, 1).finish(0).deadline_misses == -1);
}

// ---- reports ----------------------------------------------------------------

TEST_CASE("bench: JSON has the documented schema and parses back") {
  bench::Report r = report(1.0, 1);
  r.scenes[1].blocks = {100, 100, 100};
  r.meta.interleave_id = "id-1";
  r.meta.interleave_side = "head";
  r.meta.interleave_order = "ABBA";
  const nlohmann::json j = nlohmann::json::parse(bench::to_json(r).dump(1));
  CHECK(j.at("schema") == "dfp-bench/1");
  for (const char* k : {"tool", "commit", "signature", "architecture", "model", "cpu", "isa", "threads", "pinning",
                        "date", "runs", "warmup", "steps", "seed", "deadline_ms", "scene", "interleave"})
    CHECK_MESSAGE(j.at("meta").contains(k), k);
  CHECK(j.at("meta").at("commit") == "0123abcd");
  CHECK(j.at("meta").at("pinning") == "pinned to CPUs 0,1");
  CHECK(j.at("meta").at("interleave").at("side") == "head");
  for (const char* p : bench::kPhases) {
    CAPTURE(p);
    const auto& ph = j.at("phases").at(p);
    for (const char* k : {"samples", "min_ms", "p50_ms", "p90_ms", "p99_ms", "max_ms", "mean_ms", "stddev_ms"})
      CHECK_MESSAGE(ph.at(k).is_number(), k);
    CHECK(ph.at("samples_ms").is_array());
    CHECK(ph.at("samples_ms").size() == ph.at("samples").get<std::size_t>());
    CHECK(ph.at("p50_ms").get<double>() <= ph.at("p90_ms").get<double>());
    CHECK(ph.at("p90_ms").get<double>() <= ph.at("p99_ms").get<double>());
    CHECK(ph.at("p99_ms").get<double>() <= ph.at("max_ms").get<double>());
  }
  CHECK(j.at("phases").at("plan").contains("deadline_misses"));
  CHECK_FALSE(j.at("phases").at("encoder").contains("deadline_misses"));
  CHECK(j.at("phases").at("denoiser").at("samples") == 11 * 300);
  CHECK_FALSE(j.contains("blocks"));  // the first scene ran as one run
  REQUIRE(j.at("other_scenes").size() == 1);
  CHECK(j.at("other_scenes")[0].at("name") == "typical.npz");
  CHECK(j.at("other_scenes")[0].at("blocks") == nlohmann::json({100, 100, 100}));

  const bench::Report back = bench::from_json(j);
  CHECK(back.meta.signature == r.meta.signature);
  CHECK(back.meta.cpu == r.meta.cpu);
  CHECK(back.meta.threads == 2);
  CHECK(back.meta.deadline_ms == doctest::Approx(11.5));
  CHECK(back.meta.interleave_id == "id-1");
  REQUIRE(back.scenes.size() == 2);
  CHECK(back.scenes[1].name == "typical.npz");
  CHECK(back.scenes[1].blocks == std::vector<long>{100, 100, 100});
  CHECK(back.scenes[0].deadline_misses == r.scenes[0].deadline_misses);
  for (std::size_t i = 0; i < back.scenes[0].phases.size(); ++i) {
    CHECK(back.scenes[0].phases[i].name == r.scenes[0].phases[i].name);
    REQUIRE(back.scenes[0].phases[i].samples_ms.size() == r.scenes[0].phases[i].samples_ms.size());
    CHECK(back.scenes[0].phases[i].samples_ms[7] == doctest::Approx(r.scenes[0].phases[i].samples_ms[7]).epsilon(1e-4));
  }
  // A report read back compares equal to itself: no regression.
  CHECK_FALSE(bench::compare(back, back).regression());
}

TEST_CASE("bench: the work of a phase and the fraction of the in-run FMA peak its median reaches") {
  bench::Report r = report(1.0, 3);
  r.meta.kernels = "generic";
  r.meta.fma_peak_gflops = 400;
  bench::Phase* plan = r.scenes[0].find("plan");
  bench::Phase* den = r.scenes[0].find("denoiser");
  REQUIRE(plan);
  REQUIRE(den);
  plan->samples_ms = {9, 10, 11};  // p50 10 ms
  plan->gflop = 2.0;               // 2 GFLOP in 10 ms = 200 GFLOP/s = 0.5 of 400
  den->gflop = 0.04;
  CHECK(bench::peak_fraction(*plan, 400) == doctest::Approx(0.5));
  CHECK(bench::peak_fraction(*plan, 0) == 0);                                 // no peak probed
  CHECK(bench::peak_fraction(*r.scenes[0].find("solver"), 400) == 0);         // no counted work
  const nlohmann::json j = nlohmann::json::parse(bench::to_json(r).dump());
  CHECK(j.at("meta").at("kernels") == "generic");
  CHECK(j.at("meta").at("fma_peak_gflops") == 400.0);
  CHECK(j.at("phases").at("plan").at("gflop") == 2.0);
  CHECK(j.at("phases").at("plan").at("peak_fraction") == 0.5);
  CHECK(j.at("phases").at("denoiser").contains("peak_fraction"));
  CHECK_FALSE(j.at("phases").at("solver").contains("gflop"));
  CHECK_FALSE(j.at("phases").at("solver").contains("peak_fraction"));
  const bench::Report back = bench::from_json(j);
  CHECK(back.meta.kernels == "generic");
  CHECK(back.meta.fma_peak_gflops == 400.0);
  CHECK(back.scenes[0].find("plan")->gflop == 2.0);
  CHECK(back.scenes[0].find("solver")->gflop == 0);
  // The table: the peak and the kernels in the header, a GFLOP and a peak column.
  const std::string t = bench::table(r);
  CHECK(t.find("kernels generic  FMA peak 400.0 GFLOP/s (2 threads, probed in this run)") != std::string::npos);
  CHECK(t.find("GFLOP   peak") != std::string::npos);
  CHECK(t.find("   2.000   0.50") != std::string::npos);
  // A report without them (an older tool's) reads as "not counted".
  nlohmann::json old = j;
  old.at("meta").erase("fma_peak_gflops");
  old.at("phases").at("plan").erase("gflop");
  CHECK(bench::from_json(old).meta.fma_peak_gflops == 0);
  CHECK(bench::from_json(old).scenes[0].find("plan")->gflop == 0);
  nlohmann::json bad = j;
  bad.at("phases").at("plan").at("gflop") = -1.0;
  CHECK_THROWS_WITH_AS(bench::from_json(bad, "x.json"),
                       "x.json: scene 'worst-case': phase 'plan': gflop = -1.0: expected a number >= 0", dfp::Error);
  bad = j;
  bad.at("meta").at("fma_peak_gflops") = -3.0;
  CHECK_THROWS_WITH_AS(bench::from_json(bad, "x.json"), doctest::Contains("fma_peak_gflops = -3.0: expected GFLOP/s > 0 or null"),
                       dfp::Error);
  // A bf16 model on avx512bf16: peak_fraction against the VDPBF16PS peak, which meta records.
  CHECK(j.at("meta").at("bf16_peak_gflops").is_null());
  CHECK(j.at("meta").at("peak") == "fp32 fma");
  r.meta.precision = "bf16";
  r.meta.bf16_path = "avx512bf16";
  r.meta.bf16_peak_gflops = 800;
  const nlohmann::json jb = nlohmann::json::parse(bench::to_json(r).dump());
  CHECK(jb.at("meta").at("precision") == "bf16");
  CHECK(jb.at("meta").at("bf16_peak_gflops") == 800.0);
  CHECK(jb.at("meta").at("fma_peak_gflops") == 400.0);
  CHECK(jb.at("meta").at("peak") == "bf16 vdpbf16ps");
  CHECK(jb.at("phases").at("plan").at("peak_fraction") == 0.25);
  CHECK(bench::from_json(jb).meta.bf16_peak_gflops == 800.0);
  const std::string tb = bench::table(r);
  CHECK(tb.find("VDPBF16PS peak 800.0 GFLOP/s") != std::string::npos);
  CHECK(tb.find("   2.000   0.25") != std::string::npos);
  bad = jb;
  bad.at("meta").at("bf16_peak_gflops") = -1.0;
  CHECK_THROWS_WITH_AS(bench::from_json(bad, "x.json"), doctest::Contains("bf16_peak_gflops = -1.0: expected GFLOP/s > 0 or null"),
                       dfp::Error);
}

// The VDPBF16PS probe runs where the CPU has AVX512-BF16 and reads 0 elsewhere
// (its rate is a benchmark's business: bench_kernels, dfp-bench).
TEST_CASE("bench: the bf16 peak probe") {
  const double g = dfp::kernels::bench::bf16_peak_gflops(1, {}, 200'000, 1);
  if (dfp::kernels::cpu_has_avx512bf16()) {
    CHECK(g > 0);
  } else {
    CHECK(g == 0);
  }
}

TEST_CASE("bench: --kernels and --base-kernels take generated, generic or auto") {
  const std::string dir = DFP_BINARY_DIR "/tests/tools";
  const std::string cmd = std::string(DFP_BENCH_EXE) + " --model none.dfp --kernels fast > " + dir + "/kernels.txt 2>&1";
  const int rc = std::system(cmd.c_str());
  REQUIRE(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 2);
  std::ifstream f(dir + "/kernels.txt");
  std::string first;
  std::getline(f, first);
  CHECK(first == "dfp-bench: option --kernels 'fast': expected generated, generic or auto");
  const std::string cmd2 = std::string(DFP_BENCH_EXE) + " --model none.dfp --base-kernels generic > " + dir + "/kernels.txt 2>&1";
  const int rc2 = std::system(cmd2.c_str());
  REQUIRE(WIFEXITED(rc2));
  CHECK(WEXITSTATUS(rc2) == 2);
  std::ifstream f2(dir + "/kernels.txt");
  std::getline(f2, first);
  CHECK(first == "dfp-bench: --base-kernels needs --ab");
}

TEST_CASE("bench: a report with a missing, empty or negative sample list is a named error") {
  const nlohmann::json j = bench::to_json(report(1.0, 1));
  nlohmann::json broken = j;
  broken.at("phases").at("encoder").erase("samples_ms");
  CHECK_THROWS_WITH_AS(bench::from_json(broken, "x.json"),
                       "x.json: scene 'worst-case': phase 'encoder': missing field 'samples_ms'", dfp::Error);
  broken = j;
  broken.at("phases").at("plan").at("samples_ms") = nlohmann::json::array();
  CHECK_THROWS_WITH_AS(bench::from_json(broken, "x.json"),
                       "x.json: scene 'worst-case': phase 'plan': 'samples_ms' is empty (a report needs at least one "
                       "sample per phase)",
                       dfp::Error);
  broken = j;
  broken.at("other_scenes")[0].at("phases").at("solver").at("samples_ms")[3] = -0.5;
  CHECK_THROWS_WITH_AS(bench::from_json(broken, "x.json"),
                       "x.json: scene 'typical.npz': phase 'solver': samples_ms[3] = -0.5: expected a finite time >= 0 ms",
                       dfp::Error);
  broken = j;
  broken.at("phases").at("plan").at("samples_ms")[0] = "fast";
  CHECK_THROWS_WITH_AS(bench::from_json(broken, "x.json"), doctest::Contains("samples_ms[0] is not a number"),
                       dfp::Error);
  broken = j;
  broken["blocks"] = {100, 100};
  CHECK_THROWS_WITH_AS(bench::from_json(broken, "x.json"),
                       "x.json: scene 'worst-case': 'blocks' add up to 200 plans, the phases have 300", dfp::Error);
  broken = j;
  broken.erase("meta");
  CHECK_THROWS_WITH_AS(bench::from_json(broken, "x.json"), "x.json: missing field 'meta'", dfp::Error);
}

TEST_CASE("bench: CSV has the header and one quoted-as-needed row per scene and phase") {
  const std::string csv = bench::to_csv(report(1.0, 2));
  std::istringstream in(csv);
  std::string header;
  std::getline(in, header);
  CHECK(header == bench::kCsvHeader);
  CHECK(header.rfind("scene,phase,samples,min_ms,p50_ms,p90_ms,p99_ms,max_ms,mean_ms,stddev_ms", 0) == 0);
  int rows = 0;
  for (std::string line; std::getline(in, line);) {
    ++rows;
    CHECK(line.find("\"Test CPU, 2 cores\"") != std::string::npos);
    CHECK(line.find("\"pinned to CPUs 0,1\"") != std::string::npos);
  }
  CHECK(rows == int(2 * std::size(bench::kPhases)));
}

TEST_CASE("bench: the table names every phase and the facts of the run") {
  const std::string t = bench::table(report(1.0, 3));
  for (const char* p : bench::kPhases) CHECK(t.find(p) != std::string::npos);
  for (const char* s : {"0123abcd", "dfp-D64-test", "Test CPU", "avx2", "pinned to CPUs 0,1", "deadline"})
    CHECK_MESSAGE(t.find(s) != std::string::npos, s);
}

TEST_CASE("bench: machine facts") {
  CHECK(bench::cpu_model("processor\t: 0\nmodel name\t: Test CPU @ 2.0GHz  \nflags\t: fpu\n") == "Test CPU @ 2.0GHz");
  CHECK(bench::cpu_model("processor\t: 0\n") == "unknown");
  // aarch64: no model name, the implementer and part of the first CPU.
  CHECK(bench::cpu_model("processor\t: 0\nFeatures\t: fp asimd\nCPU implementer\t: 0x41\nCPU part\t: 0xd42\n"
                         "processor\t: 1\nCPU implementer\t: 0x41\nCPU part\t: 0xd05\n") ==
        "CPU implementer 0x41 part 0xd42");
  CHECK_FALSE(bench::build_commit().empty());
  const std::string d = bench::utc_now();
  CHECK(d.size() == 20);
  CHECK(d.back() == 'Z');
}

// ---- parsing the gate ----------------------------------------------------------

TEST_CASE("gate: a threshold is a finite percentage with its % sign") {
  CHECK(bench::parse_threshold("5%", "--threshold") == doctest::Approx(0.05));
  CHECK(bench::parse_threshold("0.5%", "--threshold") == doctest::Approx(0.005));
  CHECK(bench::parse_threshold("0%", "--threshold") == 0);
  CHECK(bench::parse_threshold("250%", "--threshold") == doctest::Approx(2.5));
  // Without '%', 0.05 would silently mean 0.05 %: an error that says so.
  CHECK_THROWS_WITH_AS(bench::parse_threshold("0.05", "option --threshold"),
                       doctest::Contains("option --threshold 0.05: write the threshold as a percentage with its % sign"),
                       std::invalid_argument);
  for (const char* bad : {"inf%", "nan%", "-1%", "%", "5%%", "abc%", "1e9%", " 5%", "0x10%"}) {
    CAPTURE(bad);
    CHECK_THROWS_WITH_AS(bench::parse_threshold(bad, "option --threshold"),
                         doctest::Contains("option --threshold (a percentage like 5%) expects a number in 0 .. 1000"),
                         std::invalid_argument);
  }
}

TEST_CASE("gate: --gate names phases, statistics and thresholds") {
  const bench::GateDefaults d;
  auto g = bench::parse_gate("plan:p50,p99=15%,misses,encoder", d);
  REQUIRE(g.size() == 4);
  CHECK(g[0].phase == "plan");
  CHECK(g[0].stat.name == "p50");
  CHECK(g[0].threshold == doctest::Approx(0.05));
  CHECK(g[1].stat.q == 99);
  CHECK(g[1].threshold == doctest::Approx(0.15));
  CHECK(g[2].stat.misses);
  CHECK(g[2].threshold == doctest::Approx(0.01));
  CHECK(g[3].phase == "encoder");  // a phase alone: its defaults, p50
  CHECK(g[3].stat.name == "p50");
  // "plan" alone: p50, p90, p99, misses; a later item replaces an earlier one.
  g = bench::parse_gate("plan,plan:p99=30%,denoiser:p99.9", d);
  REQUIRE(g.size() == 5);
  CHECK(g[2].stat.name == "p99");
  CHECK(g[2].threshold == doctest::Approx(0.30));
  CHECK(g[4].stat.q == doctest::Approx(99.9));
  CHECK(g[4].threshold == doctest::Approx(0.10));  // tail quantiles take --tail-threshold
  CHECK_THROWS_WITH_AS(bench::parse_gate("plann:p50", d), doctest::Contains("unknown phase 'plann' (phases: plan, "),
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(bench::parse_gate("p50", d), doctest::Contains("unknown phase 'p50'"), std::invalid_argument);
  for (const char* bad : {"plan:p100", "plan:p0", "plan:max", "plan:p5x", "plan:pnan"})
    CHECK_THROWS_WITH_AS(bench::parse_gate(bad, d), doctest::Contains("unknown statistic"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(bench::parse_gate("plan:p99=15", d), doctest::Contains("with its % sign"),
                       std::invalid_argument);
  CHECK_THROWS_AS(bench::parse_gate("plan,,encoder", d), std::invalid_argument);
}

// ---- block resampling ---------------------------------------------------------

TEST_CASE("gate: a block-weighted quantile is the percentile of the multiset it stands for") {
  const auto v = latencies(97, 1.0, 3);
  const std::vector<std::size_t> sizes = {10, 10, 10, 10, 10, 10, 10, 10, 10, 7};
  const bench::BlockSamples b(v, sizes);
  REQUIRE(b.blocks() == 10);
  Rng rng(9);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<int> w(10);
    for (auto& x : w) x = int(rng.uni() * 3);  // 0, 1 or 2 copies
    if (trial == 0) std::fill(w.begin(), w.end(), 1);
    std::vector<double> expanded;
    std::size_t off = 0;
    for (std::size_t k = 0; k < sizes.size(); ++k) {
      for (int c = 0; c < w[k]; ++c) expanded.insert(expanded.end(), v.begin() + long(off), v.begin() + long(off + sizes[k]));
      off += sizes[k];
    }
    if (expanded.empty()) continue;
    for (double q : {0.0, 1.0, 50.0, 90.0, 99.0, 99.9, 100.0}) {
      CAPTURE(trial);
      CAPTURE(q);
      CHECK(b.quantile(w, q) == doctest::Approx(dfp::stats::percentile_of(expanded, q)).epsilon(1e-12));
    }
  }
  CHECK(b.above(0)[9] == 7);
  CHECK(b.above(1e9) == std::vector<std::size_t>(10, 0));
}

TEST_CASE("gate: automatic blocks are runs of consecutive plans; recorded blocks scale to per-call phases") {
  bench::SceneRun s;
  s.phases = {{"plan", std::vector<double>(1000, 1.0)}, {"denoiser", std::vector<double>(11000, 1.0)}};
  auto sizes = bench::block_sizes(s, s.phases[0]);
  CHECK(sizes.size() == 100);  // runs of 10 = cbrt(1000) plans
  CHECK(sizes[0] == 10);
  sizes = bench::block_sizes(s, s.phases[1]);
  CHECK(sizes.size() == 100);
  CHECK(sizes[0] == 110);  // 11 calls per plan
  s.blocks = {500, 500};
  CHECK(bench::block_sizes(s, s.phases[1]) == std::vector<std::size_t>{5500, 5500});
  s.blocks.clear();
  s.phases = {{"plan", std::vector<double>(1000000, 1.0)}};
  CHECK(bench::block_sizes(s, s.phases[0]).size() == 100);  // at most 100 blocks
}

// Blocks of one run at different speeds (drift) are a source of doubt that
// resampling single samples does not see.
TEST_CASE("gate: drift between blocks widens the interval instead of faking a precise ratio") {
  Rng rng(4);
  std::vector<double> base, head;
  for (int b = 0; b < 20; ++b) {
    const double level_b = 1 + 0.1 * rng.normal(), level_h = 1 + 0.1 * rng.normal();
    for (int i = 0; i < 10; ++i) {
      base.push_back(20 * level_b * (1 + 0.02 * rng.normal()));
      head.push_back(20 * level_h * (1 + 0.02 * rng.normal()));
    }
  }
  const bench::BlockSamples bb(base, std::vector<std::size_t>(20, 10)), hb(head, std::vector<std::size_t>(20, 10));
  const bench::BlockSamples bs(base, std::vector<std::size_t>(200, 1)), hs(head, std::vector<std::size_t>(200, 1));
  const auto blocked = bench::quantile_ratio(bb, hb, 50, false, 2000, 0.95, 1);
  const auto single = bench::quantile_ratio(bs, hs, 50, false, 2000, 0.95, 1);
  CHECK(blocked.value == doctest::Approx(single.value));
  CHECK(blocked.hi - blocked.lo > 2 * (single.hi - single.lo));
}

// The case: a slower stretch of the machine (+15 %, another build
// starting) falls on the head's run when base and head run one after the
// other, and reads as a regression; interleaved, both sides see it.
TEST_CASE("gate: a step in machine speed fails sequential runs and passes interleaved ones") {
  Machine m{7};
  auto [base, head] = interleaved_aa(m);
  bench::CompareOptions o;
  const auto c = bench::compare(base, head, o);
  CHECK(c.paired);
  CHECK_FALSE(c.regression());
  const auto& p50 = check(c, "plan", "p50");
  CHECK(p50.change.lo < 1);
  CHECK(p50.change.hi > 1);
  CHECK(p50.noise >= 0);

  // The same machine, the base in the first half and the head in the second.
  bench::Report seq_base = base, seq_head = head;
  for (auto* r : {&seq_base, &seq_head}) r->meta.interleave_id.clear(), r->scenes[0].blocks.clear();
  auto& sb = seq_base.scenes[0].phases[0].samples_ms;
  auto& sh = seq_head.scenes[0].phases[0].samples_ms;
  std::vector<double> all;
  for (std::size_t i = 0; i < 20; ++i) {  // rounds in time order, both sides' blocks
    all.insert(all.end(), sb.begin() + long(i * 10), sb.begin() + long(i * 10 + 10));
    all.insert(all.end(), sh.begin() + long(i * 10), sh.begin() + long(i * 10 + 10));
  }
  sb.assign(all.begin(), all.begin() + 200);
  sh.assign(all.begin() + 200, all.end());
  const auto s = bench::compare(seq_base, seq_head, o);
  CHECK_FALSE(s.paired);
  CHECK(check(s, "plan", "p50").regression);
}

// The A/A target: the same build against itself, interleaved on a machine
// that drifts and loses time slices, passes at the default thresholds.
TEST_CASE("gate: A/A runs pass the default gate in at least 19 of 20 seeded trials") {
  int pass = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    Machine m{seed};
    auto [base, head] = interleaved_aa(m);
    bench::CompareOptions o;
    o.deadline_ms = 24;  // about the p90: misses are gated too
    const auto c = bench::compare(base, head, o);
    REQUIRE(c.checks.size() == 4);
    pass += !c.regression();
    if (c.regression()) MESSAGE("seed " << seed << ": " << c.summary());
  }
  CHECK(pass >= 19);
}

// ---- each gate statistic, failing and passing -------------------------------------------

TEST_CASE("gate: the median fails when every plan is 20% slower, and passes A/A") {
  Machine m{11};
  auto [base, head] = interleaved(m, [](double v, Rng&) { return 1.2 * v; });
  const auto c = bench::compare(base, head);
  const auto& k = check(c, "plan", "p50");
  CHECK(k.regression);
  CHECK(k.change.value == doctest::Approx(1.2).epsilon(0.02));
  CHECK(k.change.lo > 1.05);
  CHECK(c.summary().find("worst-case plan p50 +") != std::string::npos);
  // Faster is reported, never failed.
  const auto f = bench::compare(head, base);
  CHECK_FALSE(f.regression());
  CHECK(check(f, "plan", "p50").improvement);
  // At a threshold above the slow-down nothing fails; an absolute floor above it silences it too.
  bench::CompareOptions o;
  o.defaults.threshold = o.defaults.tail_threshold = 0.30;
  CHECK_FALSE(bench::compare(base, head, o).regression());
  o = {};
  o.min_delta_ms = 100;
  CHECK_FALSE(check(bench::compare(base, head, o), "plan", "p50").regression);

  auto [b2, h2] = interleaved_aa(Machine{12});
  CHECK_FALSE(check(bench::compare(b2, h2), "plan", "p50").regression);
}

TEST_CASE("gate: p90 fails when a fifth of the plans are 50% slower, the median barely moved") {
  Machine m{13};
  m.spike_p = 0;
  // One plan in five of the head takes 1.5x as long.
  auto [base, head] = interleaved(m, [](double v, Rng& r) { return r.uni() < 0.2 ? 1.5 * v : v; });
  const auto c = bench::compare(base, head);
  CHECK(check(c, "plan", "p90").regression);
  CHECK_FALSE(check(c, "plan", "p50").regression);
  auto [b2, h2] = interleaved_aa(m);
  CHECK_FALSE(check(bench::compare(b2, h2), "plan", "p90").regression);
}

// The target: a change that leaves the median alone and doubles
// p99 fails the gate, and the verdict names the statistic.
std::pair<bench::Report, bench::Report> planted_p99() {
  Machine m{14};
  m.rounds = 30;
  m.spike_p = 0;
  m.drift = 0.01;
  m.step = 1;
  return interleaved(m, [](double v, Rng& r) { return r.uni() < 0.03 ? 2.2 * v : v; });
}

TEST_CASE("gate: a planted regression that doubles p99 and leaves the median alone fails on p99") {
  auto [base, head] = planted_p99();
  const bench::Stats sb = dfp::stats::summarize(base.scenes[0].phases[0].samples_ms);
  const bench::Stats sh = dfp::stats::summarize(head.scenes[0].phases[0].samples_ms);
  REQUIRE(sh.p99 / sb.p99 > 1.9);                         // p99 doubled
  REQUIRE(std::abs(sh.p50 / sb.p50 - 1) < 0.03);          // the median is not
  const auto c = bench::compare(base, head);
  CHECK(c.regression());
  CHECK(check(c, "plan", "p99").regression);
  CHECK_FALSE(check(c, "plan", "p50").regression);
  CHECK_FALSE(check(c, "plan", "p90").regression);
  CHECK(c.summary().rfind("REGRESSION: worst-case plan p99 +", 0) == 0);
  // The tail passes A/A.
  auto [b2, h2] = interleaved_aa(Machine{15});
  CHECK_FALSE(check(bench::compare(b2, h2), "plan", "p99").regression);
}

// The case: 3x on the slowest 5 % of the plans (p99 roughly
// tripled), on a shared machine's noise. With 200 plans per side the p99's
// A/A noise is wider than its 10 % threshold: the gate must say
// "regression" or "inconclusive", never "ok". With 1000 plans it resolves.
std::pair<bench::Report, bench::Report> planted_tail(std::uint64_t seed, long rounds) {
  Machine m{seed};
  m.rounds = rounds;  // 10 plans a block, one block per side per round
  return interleaved(m, [](double v, Rng& r) { return r.uni() < 0.05 ? 3 * v : v; });
}

TEST_CASE("gate: a planted 3x on the slowest 5 % of 200 plans is never ok; of 1000 it is a regression") {
  int regressions = 0, inconclusive = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    auto [base, head] = planted_tail(100 + seed, 20);
    const auto c = bench::compare(base, head);
    const auto& k = check(c, "plan", "p99");
    INFO("seed " << seed << ": " << c.summary());
    CHECK((k.regression || k.inconclusive));
    CHECK((c.regression() || c.inconclusive()));
    regressions += k.regression;
    inconclusive += k.inconclusive;
    if (k.inconclusive) {
      CHECK(k.noise > k.threshold);
      CHECK(k.change.hi > 1 + k.threshold);
      CHECK(k.verdict() == "INCONCLUSIVE");
    }
  }
  MESSAGE("200 plans: " << regressions << " regressions, " << inconclusive << " inconclusive of 10");
  CHECK(inconclusive > 0);  // the case the third verdict is for occurs
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    auto [base, head] = planted_tail(200 + seed, 100);
    const auto c = bench::compare(base, head);
    INFO("seed " << seed << ": " << c.summary());
    CHECK(check(c, "plan", "p99").regression);
  }
}

TEST_CASE("gate: an inconclusive check makes the comparison inconclusive, unless one regressed") {
  auto [base, head] = planted_tail(101, 20);
  bench::Comparison c = bench::compare(base, head);
  for (auto& k : c.checks) k.regression = false, k.inconclusive = false;
  CHECK_FALSE(c.inconclusive());
  bench::Check& p99 = c.checks.front();
  p99.inconclusive = true;
  CHECK(c.inconclusive());
  CHECK(c.summary().rfind("INCONCLUSIVE", 0) == 0);
  const auto j = bench::verdict_json(c, base, head);
  CHECK(j.at("verdict") == "inconclusive");
  CHECK(j.at("inconclusive") == nlohmann::json({p99.label()}));
  CHECK(bench::verdict_markdown(c, base, head).find("**INCONCLUSIVE**") != std::string::npos);
  c.checks.back().regression = true;
  CHECK_FALSE(c.inconclusive());
  CHECK(bench::verdict_json(c, base, head).at("verdict") == "fail");
}

TEST_CASE("gate: deadline misses fail when 10% more plans miss it, and pass A/A") {
  Machine m{16};
  m.spike_p = 0;
  m.step = 1;
  // Every tenth plan of the head is 6 ms slower: over the 24 ms deadline.
  auto [base, head] = interleaved(m, [](double v, Rng& r) { return r.uni() < 0.1 ? v + 6 : v; });
  bench::CompareOptions o;
  o.deadline_ms = 24;
  const auto c = bench::compare(base, head, o);
  const auto& k = check(c, "plan", "misses");
  CHECK(k.regression);
  CHECK(k.head_count > k.base_count);
  CHECK(k.change.lo > 0.01);
  CHECK_FALSE(check(c, "plan", "p50").regression);
  auto [b2, h2] = interleaved_aa(m);
  CHECK_FALSE(check(bench::compare(b2, h2, o), "plan", "misses").regression);
  // Without a deadline there is no misses check; asking for one is an error.
  CHECK(bench::compare(b2, h2).checks.size() == 3);
  o = {};
  o.gate = bench::parse_gate("plan:misses", o.defaults);
  o.gate_given = true;
  CHECK_THROWS_WITH_AS(bench::compare(b2, h2, o), doctest::Contains("plan:misses needs a deadline"), dfp::Error);
}

TEST_CASE("gate: --gate limits which checks can fail; the others are still reported") {
  bench::Report base = report(1.0, 50), head = report(1.0, 51);
  // Work moved into "caches": slower there, the whole plan unchanged.
  for (auto& s : head.scenes)
    for (auto& v : s.find("caches")->samples_ms) v *= 1.5;
  bench::CompareOptions o;
  CHECK(bench::compare(base, head, o).regression());
  o.gate = bench::parse_gate("plan", o.defaults);
  o.gate_given = true;
  const bench::Comparison c = bench::compare(base, head, o);
  CHECK_FALSE(c.regression());
  const auto& k = check(c, "caches", "p50");
  CHECK(k.slower);
  CHECK_FALSE(k.gated);
  CHECK(bench::compare_table(c, base, head).find("slower (not gated)") != std::string::npos);
}

TEST_CASE("gate: the bootstrap is deterministic, one stream per check") {
  bench::Report base = report(1.0, 60), head = report(1.1, 61);
  const auto x = bench::compare(base, head), y = bench::compare(base, head);
  REQUIRE(x.checks.size() == y.checks.size());
  for (std::size_t i = 0; i < x.checks.size(); ++i) {
    CHECK(x.checks[i].change.lo == y.checks[i].change.lo);
    CHECK(x.checks[i].change.hi == y.checks[i].change.hi);
    CHECK(x.checks[i].change.lo <= x.checks[i].change.value);
    CHECK(x.checks[i].change.value <= x.checks[i].change.hi);
  }
  // Dropping a scene does not change the other scene's intervals.
  head.scenes.pop_back();
  const auto z = bench::compare(base, head);
  CHECK(z.checks[0].change.lo == x.checks[0].change.lo);
  // A higher confidence, a wider interval.
  bench::CompareOptions o;
  o.confidence = 0.99;
  const auto w = bench::compare(base, head, o);
  CHECK(w.checks[0].change.lo <= z.checks[0].change.lo);
  CHECK(w.checks[0].change.hi >= z.checks[0].change.hi);
}

TEST_CASE("gate: reports of different models or ISA paths are an error unless asked for") {
  bench::Report base = report(1.0, 40), head = report(1.0, 41);
  head.meta.signature = "dfp-other";
  CHECK_THROWS_WITH_AS(bench::compare(base, head),
                       "the reports are not comparable: different models: base dfp-D64-test, head dfp-other "
                       "(--allow-mismatch compares them anyway)",
                       dfp::Error);
  head.meta.signature = base.meta.signature;
  head.meta.isa = "avx512";
  CHECK_THROWS_WITH_AS(bench::compare(base, head), doctest::Contains("different ISA paths: base avx2, head avx512"),
                       dfp::Error);
  bench::CompareOptions o;
  o.allow_mismatch = true;
  head.scenes.pop_back();
  head.scenes[0].phases.pop_back();
  const bench::Comparison c = bench::compare(base, head, o);
  bool isa_note = false, scene_note = false, phase_note = false;
  for (const auto& n : c.notes) {
    isa_note = isa_note || n.find("different ISA paths") != std::string::npos;
    scene_note = scene_note || n.find("typical.npz only in base") != std::string::npos;
    phase_note = phase_note || n.find("phase stitch only in base") != std::string::npos;
  }
  CHECK(isa_note);
  CHECK(scene_note);
  CHECK(phase_note);
  // CPUs, threads and pinning are notes, never errors.
  head = report(1.0, 41);
  head.meta.cpu = "Other CPU";
  head.meta.threads = 1;
  CHECK_NOTHROW(bench::compare(base, head));
}

// ---- the verdict for machines -----------------------------------------------------

TEST_CASE("gate: the verdict as JSON and Markdown names every check and the failing one") {
  auto [base, head] = planted_p99();
  const auto c = bench::compare(base, head);
  const nlohmann::json v = nlohmann::json::parse(bench::verdict_json(c, base, head).dump());
  CHECK(v.at("schema") == "dfp-bench-verdict/1");
  CHECK(v.at("verdict") == "fail");
  CHECK(v.at("regressions") == nlohmann::json({"worst-case plan p99"}));
  CHECK(v.at("paired") == true);
  REQUIRE(v.at("checks").size() == c.checks.size());
  for (const auto& k : v.at("checks")) {
    for (const char* f : {"scene", "phase", "statistic", "unit", "base", "head", "change", "interval", "threshold",
                          "noise", "gated", "verdict"})
      CHECK_MESSAGE(k.contains(f), f);
    CHECK(k.at("interval").size() == 2);
    if (k.at("statistic") == "p99") CHECK(k.at("verdict") == "fail");
    if (k.at("statistic") == "p50") CHECK(k.at("verdict") == "pass");
  }
  const std::string md = bench::verdict_markdown(c, base, head);
  CHECK(md.rfind("### dfp-bench latency gate: **REGRESSION**", 0) == 0);
  CHECK(md.find("| worst-case | plan | p99 |") != std::string::npos);
  CHECK(md.find("**REGRESSION** |") != std::string::npos);
  const auto [b2, h2] = interleaved_aa(Machine{3});
  const auto pass = bench::compare(b2, h2);
  CHECK(bench::verdict_json(pass, b2, h2).at("verdict") == "pass");
  CHECK(bench::verdict_markdown(pass, b2, h2).rfind("### dfp-bench latency gate: pass", 0) == 0);
  const bench::SvgVerdict sv = bench::svg_verdict(c);
  CHECK(sv.regression);
  const std::string svg = bench::latency_svg(head, &base, &sv, 24);
  CHECK(svg.find("id=\"verdict\"") != std::string::npos);
  CHECK(svg.find("REGRESSION: worst-case plan p99") != std::string::npos);
  CHECK(svg.find("id=\"deadline\"") != std::string::npos);
}

// The command line end to end on the planted reports: exit status 1 and the
// statistic named; the same report against itself exits 0.
namespace {

// dfp-bench --report <stem>-head.json --compare <stem>-base.json with a
// verdict file, as a CI job runs it: its exit status, its output and the
// verdict JSON.
struct CliVerdict {
  int status = -1;
  std::string output;
  nlohmann::json verdict;
};
CliVerdict compare_cli(const bench::Report& base, const bench::Report& head, const std::string& stem) {
  const std::string p = DFP_BINARY_DIR "/tests/tools/" + stem;
  bench::save_json(base, p + "-base.json");
  bench::save_json(head, p + "-head.json");
  const std::string cmd = std::string(DFP_BENCH_EXE) + " --report " + p + "-head.json --compare " + p +
                          "-base.json --verdict-json " + p + "-verdict.json > " + p + ".txt 2>&1";
  const int rc = std::system(cmd.c_str());
  REQUIRE(WIFEXITED(rc));
  CliVerdict v;
  v.status = WEXITSTATUS(rc);
  std::ifstream f(p + ".txt");
  std::stringstream ss;
  ss << f.rdbuf();
  v.output = ss.str();
  std::ifstream vf(p + "-verdict.json");
  if (vf) v.verdict = nlohmann::json::parse(vf);
  return v;
}

}  // namespace

TEST_CASE("gate: dfp-bench --compare exits 1 on the planted p99 regression and names it") {
  auto [base, head] = planted_p99();
  const CliVerdict v = compare_cli(base, head, "planted");
  INFO(v.output);
  CHECK(v.status == 1);
  CHECK(v.output.find("REGRESSION: worst-case plan p99 +") != std::string::npos);
  CHECK(v.verdict.at("regressions") == nlohmann::json({"worst-case plan p99"}));
  CHECK(compare_cli(base, base, "planted-same").status == 0);
}

TEST_CASE("gate: dfp-bench --compare exits 3 on an unresolved check and says INCONCLUSIVE") {
  // The first seed of the 200-plan planted tail whose p99 is inconclusive.
  std::pair<bench::Report, bench::Report> run;
  bool found = false;
  for (std::uint64_t seed = 1; seed <= 10 && !found; ++seed) {
    run = planted_tail(100 + seed, 20);
    const auto c = bench::compare(run.first, run.second);
    found = c.inconclusive();
  }
  REQUIRE(found);
  const CliVerdict v = compare_cli(run.first, run.second, "tail");
  INFO(v.output);
  CHECK(v.status == 3);
  CHECK(v.output.find("INCONCLUSIVE") != std::string::npos);
  CHECK(v.verdict.at("verdict") == "inconclusive");
}

// ---- dfp-soak's memory verdict ------------------------------------------------

TEST_CASE("soak: a one-time step after the warm-up is not a leak; growth that goes on is") {
  using dfp::soak::memory_verdict;
  // The failing CI run's numbers: 9 pages once, right after the warm-up,
  // then the same count at every tenth. The old rule (growth from the
  // warm-up's sample, tolerance 8) failed it.
  const long step9[10] = {2468, 2468, 2468, 2468, 2468, 2468, 2468, 2468, 2468, 2468};
  auto v = memory_verdict(2459, step9, 10, 2468, 8, 256);
  CHECK(v.ok());
  CHECK(v.step == 9);
  CHECK(v.growth == 0);
  CHECK(v.peak == 0);
  // A leak of one page every tenth: 9 pages after the first tenth.
  long leak[10];
  for (int k = 0; k < 10; ++k) leak[k] = 2459 + k;
  v = memory_verdict(2459, leak, 10, 2469, 8, 256);
  CHECK(v.grows);
  CHECK_FALSE(v.ok());
  CHECK(v.growth == 10);
  // Growth only at the end, or a peak in the middle that went away.
  const long flat[10] = {2459, 2459, 2459, 2459, 2459, 2459, 2459, 2459, 2459, 2459};
  CHECK(memory_verdict(2459, flat, 10, 2468, 8, 256).grows);
  CHECK_FALSE(memory_verdict(2459, flat, 10, 2467, 8, 256).grows);
  long bump[10] = {2459, 2459, 2459, 2459, 2480, 2459, 2459, 2459, 2459, 2459};
  v = memory_verdict(2459, bump, 10, 2459, 8, 256);
  CHECK(v.grows);
  CHECK(v.peak == 21);
  // A step past its own tolerance fails as a step, not as a leak.
  const long big[10] = {2800, 2800, 2800, 2800, 2800, 2800, 2800, 2800, 2800, 2800};
  v = memory_verdict(2459, big, 10, 2800, 8, 256);
  CHECK(v.step_large);
  CHECK_FALSE(v.grows);
  CHECK_FALSE(v.ok());
  // No sample taken: the warm-up's reading is the baseline; an unreadable
  // statm (-1) fails.
  CHECK(memory_verdict(2459, nullptr, 0, 2468, 8, 256).grows);
  CHECK(memory_verdict(-1, flat, 10, 2459, 8, 256).grows);
}

// The probe pins its own threads: pinned from the caller through a handle,
// a probe thread that had already finished (its kernel thread id zeroed in
// the handle) made sched_setaffinity pin the CALLER instead. A caller pinned
// to one CPU (as a planner pins its calling thread) is where that happened:
// probe thread 0 on the caller's CPU, thread 1 created there too (before it
// is moved to its own), ran to its end before the caller got the CPU back,
// and dfp-bench's planning thread was left on the worker's CPU for the
// whole run.
TEST_CASE("the FMA-peak probe leaves the calling thread's CPU affinity as it was") {
  const dfp::kernels::Isa isa = dfp::kernels::active_isa();
  const auto affinity = [] {
    cpu_set_t s;
    CPU_ZERO(&s);
    sched_getaffinity(0, sizeof s, &s);
    return s;
  };
  const cpu_set_t all = affinity();
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &all)) cpus.push_back(c);
  REQUIRE(!cpus.empty());
  int pinned = -1, changed = 0;
  std::thread caller([&] {
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpus.front(), &one);
    pinned = pthread_setaffinity_np(pthread_self(), sizeof one, &one);
    for (int round = 0; round < 5; ++round) {
      dfp::kernels::bench::fma_peak_gflops(isa, 2, {cpus.front(), cpus.back()}, 0, 2);
      const cpu_set_t after = affinity();
      if (!CPU_EQUAL(&one, &after)) ++changed;
    }
  });
  caller.join();
  REQUIRE(pinned == 0);
  CHECK(changed == 0);
}
