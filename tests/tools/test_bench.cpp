// dfp-bench's library: statistics, the report formats and the regression
// gate, on synthetic samples (no planner runs here).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <sstream>

#include "model/io/error.h"
#include "tools/dfp-bench/bench_lib.h"

namespace bench = dfp::bench;

namespace {

// Latency-like samples: a floor plus a right-skewed (log-normal) jitter,
// from a fixed-seed generator so every run of the test sees the same data.
std::vector<double> latencies(std::size_t n, double scale, std::uint64_t seed) {
  std::uint64_t s = seed * 0x9E3779B97F4A7C15ull + 1;
  auto uni = [&s]() {
    s ^= s << 13, s ^= s >> 7, s ^= s << 17;
    return (double(s >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  };
  std::vector<double> v;
  for (std::size_t i = 0; i < n; ++i) {
    const double g = std::sqrt(-2 * std::log(uni())) * std::cos(6.283185307179586 * uni());
    v.push_back(scale * (10.0 + std::exp(0.5 * g)));
  }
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
    for (const char* p : bench::kPhases)
      s.phases.push_back({p, latencies(std::string(p) == "denoiser" ? 11 * n : n, scale, ++k)});
    s.deadline_misses = 0;
    for (double v : s.phases[0].samples_ms) s.deadline_misses += v > r.meta.deadline_ms;
    r.scenes.push_back(std::move(s));
  }
  return r;
}

}  // namespace

TEST_CASE("bench: percentiles interpolate between order statistics") {
  const std::vector<double> v = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  CHECK(bench::percentile(v, 0) == 1);
  CHECK(bench::percentile(v, 100) == 10);
  CHECK(bench::percentile(v, 50) == doctest::Approx(5.5));
  CHECK(bench::percentile(v, 90) == doctest::Approx(9.1));
  const bench::Stats s = bench::summarize({4, 1, 3, 2});
  CHECK(s.n == 4);
  CHECK(s.min == 1);
  CHECK(s.max == 4);
  CHECK(s.p50 == doctest::Approx(2.5));
  CHECK(s.mean == doctest::Approx(2.5));
  CHECK(s.stddev == doctest::Approx(std::sqrt(5.0 / 3.0)));  // sample standard deviation
  CHECK(bench::summarize({}).n == 0);
}

TEST_CASE("bench: the recorder turns PhaseTimes into phases, with the denoiser per call and summed") {
  bench::Recorder rec("s", 2, 3);
  dfp::PhaseTimes t;
  t.normalise = 0.1, t.encoder = 2, t.caches = 0.3, t.solver = 0.05, t.stitch = 0.01;
  t.calls = 3;
  t.denoiser[0] = 0.5, t.denoiser[1] = 0.25, t.denoiser[2] = 0.25;
  rec.add(t, 4.0);
  rec.add(t, 6.0);
  const bench::SceneRun r = rec.finish(5.0);
  REQUIRE(r.phases.size() == std::size(bench::kPhases));
  CHECK(r.find("plan")->samples_ms == std::vector<double>{4.0, 6.0});
  CHECK(r.find("denoiser")->samples_ms.size() == 6);
  CHECK(r.find("denoiser_sum")->samples_ms == std::vector<double>{1.0, 1.0});
  CHECK(r.find("encoder")->samples_ms == std::vector<double>{2.0, 2.0});
  CHECK(r.deadline_misses == 1);
}

TEST_CASE("bench: JSON has the documented schema and parses back") {
  const bench::Report r = report(1.0, 1);
  const nlohmann::json j = nlohmann::json::parse(bench::to_json(r).dump(1));
  CHECK(j.at("schema") == "dfp-bench/1");
  for (const char* k : {"tool", "commit", "signature", "architecture", "model", "cpu", "isa", "threads", "pinning",
                        "date", "runs", "warmup", "steps", "seed", "deadline_ms", "scene"})
    CHECK_MESSAGE(j.at("meta").contains(k), k);
  CHECK(j.at("meta").at("commit") == "0123abcd");
  CHECK(j.at("meta").at("pinning") == "pinned to CPUs 0,1");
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
  REQUIRE(j.at("other_scenes").size() == 1);
  CHECK(j.at("other_scenes")[0].at("name") == "typical.npz");

  const bench::Report back = bench::from_json(j);
  CHECK(back.meta.signature == r.meta.signature);
  CHECK(back.meta.cpu == r.meta.cpu);
  CHECK(back.meta.threads == 2);
  CHECK(back.meta.deadline_ms == doctest::Approx(11.5));
  REQUIRE(back.scenes.size() == 2);
  CHECK(back.scenes[1].name == "typical.npz");
  CHECK(back.scenes[0].deadline_misses == r.scenes[0].deadline_misses);
  for (std::size_t i = 0; i < back.scenes[0].phases.size(); ++i) {
    CHECK(back.scenes[0].phases[i].name == r.scenes[0].phases[i].name);
    REQUIRE(back.scenes[0].phases[i].samples_ms.size() == r.scenes[0].phases[i].samples_ms.size());
    CHECK(back.scenes[0].phases[i].samples_ms[7] == doctest::Approx(r.scenes[0].phases[i].samples_ms[7]).epsilon(1e-4));
  }
  // A report read back compares equal to itself: no regression.
  CHECK_FALSE(bench::compare(back, back).regression());

  nlohmann::json broken = j;
  broken.at("phases").at("encoder").erase("samples_ms");
  CHECK_THROWS_WITH_AS(bench::from_json(broken, "x.json"), doctest::Contains("samples_ms"), dfp::Error);
  broken = j;
  broken.erase("meta");
  CHECK_THROWS_AS(bench::from_json(broken, "x.json"), dfp::Error);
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

TEST_CASE("bench: a run 20% slower is flagged at 5%, a same-distribution run is not") {
  const bench::Report base = report(1.0, 10);
  const bench::Report same = report(1.0, 20);     // other samples, same distribution
  const bench::Report slower = report(1.2, 30);   // every phase 20% slower
  bench::CompareOptions o;
  o.threshold = 0.05;

  const bench::Comparison c_same = bench::compare(base, same, o);
  REQUIRE(c_same.phases.size() == 2 * std::size(bench::kPhases));
  CHECK_FALSE(c_same.regression());
  for (const auto& d : c_same.phases) {
    CAPTURE(d.phase);
    CHECK(d.ratio.lo <= 1.0 + 0.02);
    CHECK(d.ratio.hi >= 1.0 - 0.02);
    CHECK_FALSE(d.regression);
  }

  const bench::Comparison c_slow = bench::compare(base, slower, o);
  CHECK(c_slow.regression());
  for (const auto& d : c_slow.phases) {
    CAPTURE(d.phase);
    CHECK(d.regression);
    CHECK(d.ratio.ratio == doctest::Approx(1.2).epsilon(0.02));
    CHECK(d.ratio.lo > 1.05);
  }
  // Faster is reported, never failed.
  const bench::Comparison c_fast = bench::compare(slower, base, o);
  CHECK_FALSE(c_fast.regression());
  CHECK(c_fast.phases[0].improvement);

  // At a threshold above the slow-down nothing fails.
  o.threshold = 0.30;
  CHECK_FALSE(bench::compare(base, slower, o).regression());
  // An absolute floor above the difference silences it too.
  o.threshold = 0.05;
  o.min_delta_ms = 100;
  CHECK_FALSE(bench::compare(base, slower, o).regression());

  const std::string table = bench::compare_table(c_slow, base, slower, bench::CompareOptions{});
  CHECK(table.find("REGRESSION") != std::string::npos);
  CHECK(table.find("worst-case") != std::string::npos);
}

TEST_CASE("bench: the bootstrap is deterministic and brackets the ratio") {
  const auto a = latencies(200, 1.0, 5), b = latencies(200, 1.1, 6);
  const bench::Interval x = bench::median_ratio(a, b, 2000, 0.95, 7);
  const bench::Interval y = bench::median_ratio(a, b, 2000, 0.95, 7);
  CHECK(x.lo == y.lo);
  CHECK(x.hi == y.hi);
  CHECK(x.lo <= x.ratio);
  CHECK(x.ratio <= x.hi);
  CHECK(x.ratio == doctest::Approx(1.1).epsilon(0.03));
  // A wider interval at a higher confidence.
  const bench::Interval w = bench::median_ratio(a, b, 2000, 0.99, 7);
  CHECK(w.lo <= x.lo);
  CHECK(w.hi >= x.hi);
}

TEST_CASE("bench: mismatched reports are noted, unmatched scenes and phases skipped") {
  bench::Report base = report(1.0, 40), head = report(1.0, 41);
  head.meta.signature = "dfp-other";
  head.scenes.pop_back();
  head.scenes[0].phases.pop_back();
  const bench::Comparison c = bench::compare(base, head);
  CHECK(c.phases.size() == std::size(bench::kPhases) - 1);
  bool model_note = false, scene_note = false;
  for (const auto& n : c.notes) {
    model_note = model_note || n.find("different models") != std::string::npos;
    scene_note = scene_note || n.find("typical.npz only in base") != std::string::npos;
  }
  CHECK(model_note);
  CHECK(scene_note);
}

TEST_CASE("bench: machine facts") {
  CHECK(bench::cpu_model("processor\t: 0\nmodel name\t: Test CPU @ 2.0GHz  \nflags\t: fpu\n") == "Test CPU @ 2.0GHz");
  CHECK(bench::cpu_model("processor\t: 0\n") == "unknown");
  CHECK_FALSE(bench::build_commit().empty());
  const std::string d = bench::utc_now();
  CHECK(d.size() == 20);
  CHECK(d.back() == 'Z');
}

TEST_CASE("bench: --gate limits which phases can fail; the others are still reported") {
  bench::Report base = report(1.0, 50), head = report(1.0, 51);
  // Work moved into "caches": slower there, the whole plan unchanged.
  for (auto& s : head.scenes)
    for (auto& v : s.phases[3].samples_ms) v *= 1.5;
  bench::CompareOptions o;
  CHECK(bench::compare(base, head, o).regression());
  o.gate = {"plan"};
  const bench::Comparison c = bench::compare(base, head, o);
  CHECK_FALSE(c.regression());
  bool reported = false;
  for (const auto& d : c.phases) reported = reported || (d.phase == "caches" && d.slower && !d.gated);
  CHECK(reported);
  CHECK(bench::compare_table(c, base, head, o).find("not gated") != std::string::npos);
}
