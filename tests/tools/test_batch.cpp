// dfp-batch's library: the scene list a command line names, --shard, and
// the JSON Lines records of a run with failing scenes in the middle, on the
// small golden DFP model.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include <dfp/error.h>
#include "model/io/readers.h"
#include "tests/common/cases.h"
#include "tools/common/plan_json.h"
#include "tools/dfp-batch/batch_lib.h"

namespace batch = dfp::batch;
namespace fs = std::filesystem;

namespace {

const std::string kWork = DFP_BINARY_DIR "/tests/tools/batch-work";

void touch(const std::string& path, const std::string& text = "x") {
  std::ofstream f(path);
  f << text;
}

std::vector<nlohmann::json> lines(const std::string& text) {
  std::vector<nlohmann::json> v;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) v.push_back(nlohmann::json::parse(line));
  return v;
}

}  // namespace

TEST_CASE("batch: files, directories and lists expand to one scene list in order") {
  fs::remove_all(kWork);
  fs::create_directories(kWork + "/dir/sub");
  for (const char* f : {"dir/b.npz", "dir/a.npz", "dir/notes.txt", "dir/sub/c.npz", "one.npz"}) touch(kWork + "/" + f);
  touch(kWork + "/list.txt", "# scenes of the evaluation\n" + kWork + "/one.npz\n\n   " + kWork + "/dir/b.npz  \r\n");
  const auto v = batch::expand_inputs({kWork + "/one.npz", kWork + "/dir", "@" + kWork + "/list.txt", "worst-case:3"});
  const std::vector<std::string> expected = {kWork + "/one.npz",   kWork + "/dir/a.npz", kWork + "/dir/b.npz",
                                             kWork + "/one.npz",   kWork + "/dir/b.npz", "worst-case:3"};
  CHECK(v == expected);
  CHECK(batch::worst_case_names(2) == std::vector<std::string>{"worst-case:1", "worst-case:2"});
  CHECK_THROWS_WITH_AS(batch::expand_inputs({kWork + "/missing.npz"}),
                       (kWork + "/missing.npz: no such scene file or directory").c_str(), dfp::Error);
  CHECK_THROWS_WITH_AS(batch::expand_inputs({"@" + kWork + "/missing.txt"}),
                       (kWork + "/missing.txt: cannot read the scene list").c_str(), dfp::Error);
}

TEST_CASE("batch: --shard i/n covers every scene exactly once over all shards") {
  for (std::size_t n : {0, 1, 2, 7, 100, 1001}) {
    for (long count : {1, 2, 3, 7, 64}) {
      CAPTURE(n);
      CAPTURE(count);
      std::vector<int> seen(n, 0);
      std::size_t smallest = std::numeric_limits<std::size_t>::max(), largest = 0;
      for (long i = 0; i < count; ++i) {
        const auto p = batch::shard_positions(n, {i, count});
        CHECK(std::is_sorted(p.begin(), p.end()));
        for (std::size_t k : p) {
          REQUIRE(k < n);
          ++seen[k];
        }
        smallest = std::min(smallest, p.size());
        largest = std::max(largest, p.size());
      }
      CHECK(std::all_of(seen.begin(), seen.end(), [](int s) { return s == 1; }));
      CHECK(largest - smallest <= 1);  // balanced
    }
  }
  const batch::Shard s = batch::parse_shard("3/4");
  CHECK(s.index == 3);
  CHECK(s.count == 4);
  CHECK(batch::parse_shard("0/1").count == 1);
  CHECK_THROWS_WITH_AS(batch::parse_shard("4/4"),
                       "option --shard (i/n): i expects an integer in 0 .. 3, got '4'", std::invalid_argument);
  CHECK_THROWS_WITH_AS(batch::parse_shard("1/0"),
                       "option --shard (i/n): n expects an integer in 1 .. 1000000000, got '0'", std::invalid_argument);
  for (const char* bad : {"-1/4", "1", "a/2", "1/2/3", "", "1/", "/2"}) {
    CAPTURE(bad);
    CHECK_THROWS_AS(batch::parse_shard(bad), std::invalid_argument);
  }
}

// A run over four scenes: good, unreadable, one whose ego state is NaN
// (refused by the scene validation), good. Every scene gets its record, in
// input order, and the good ones are the plans dfp-plan would make.
TEST_CASE("batch: JSON Lines with failing scenes in the middle: every record, in order, the others planned") {
  fs::create_directories(kWork);
  auto model = dfp::test::load_case("dfp_small");
  const dfp::Config& c = model->config();
  const std::string good0 = dfp::test::data("dfp_small/scene_0.npz"), good2 = dfp::test::data("dfp_small/scene_2.npz");
  const std::string broken = kWork + "/broken.npz", nan_scene = kWork + "/nan.npz";
  touch(broken, "not a zip archive");
  auto arrays = dfp::io::read_npz(dfp::test::data("dfp_small/scene_1.npz"));
  {
    auto& t = arrays.at("ego_current_state");
    float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(t.bytes.data(), &nan, sizeof nan);
    REQUIRE(t.dtype == dfp::io::DType::f32);
  }
  dfp::io::write_npz(nan_scene, arrays);
  const std::vector<std::string> scenes = {good0, broken, nan_scene, good2};
  const std::vector<std::size_t> all = {0, 1, 2, 3};

  for (int jobs : {1, 2}) {
    CAPTURE(jobs);
    batch::Options o;
    o.jobs = jobs;
    o.pin = false;
    o.plan.seed = 5;
    std::ostringstream out;
    std::vector<long> progress;
    const auto r = batch::run(model, scenes, all, o, out, [&](long done, long total, double) {
      CHECK(total == 4);
      progress.push_back(done);
    });
    CHECK(r.ok == 2);
    CHECK(r.failed == 2);
    CHECK(progress == std::vector<long>{1, 2, 3, 4});
    const auto rec = lines(out.str());
    REQUIRE(rec.size() == 4);
    for (std::size_t i = 0; i < 4; ++i) {
      CHECK(rec[i].at("index") == i);
      CHECK(rec[i].at("scene") == scenes[i]);
    }
    CHECK(rec[1].at("ok") == false);
    CHECK(rec[1].at("stage") == "load");
    CHECK(rec[1].at("error").get<std::string>().rfind(broken + ": ", 0) == 0);
    CHECK(rec[2].at("ok") == false);
    CHECK(rec[2].at("stage") == "load");
    CHECK(rec[2].at("error").get<std::string>().rfind(nan_scene + ": ", 0) == 0);
    CHECK(rec[2].at("error").get<std::string>().find("ego_current_state") != std::string::npos);
    for (std::size_t i : {0, 3}) {
      CAPTURE(i);
      CHECK(rec[i].at("ok") == true);
      CHECK(rec[i].at("seed") == 5);
      CHECK(rec[i].at("signature") == c.signature());
      const auto& timing = rec[i].at("timing_ms");
      CHECK(timing.at("denoiser_calls") == c.sampler.steps + 1);
      CHECK(timing.at("total").get<double>() > 0);
      for (const char* p : {"normalise", "encoder", "caches", "denoiser_sum", "solver", "stitch"})
        CHECK_MESSAGE(timing.contains(p), p);
      CHECK(rec[i].at("planner").at("threads") == 1);
      // The same trajectory as one planner planning that scene alone.
      dfp::PlannerOptions po;
      po.threads = 1;
      po.pin = false;
      dfp::Planner planner(model, po);
      dfp::PlanOptions opt;
      opt.seed = 5;
      const dfp::Plan plan = planner.plan(dfp::Scene::from_npz(scenes[i], c), opt);
      CHECK(rec[i].at("trajectory") == nlohmann::json::parse(dfp::tools::points_json(plan.ego).dump()));
      CHECK(rec[i].at("trajectory").size() == std::size_t(c.future_len));
    }
  }

  // One shard of the list: only its positions, the index still the position in the whole list.
  std::ostringstream out;
  batch::Options o;
  o.pin = false;
  const auto r = batch::run(model, scenes, batch::shard_positions(4, {1, 2}), o, out);
  const auto rec = lines(out.str());
  REQUIRE(rec.size() == 2);
  CHECK(rec[0].at("index") == 1);
  CHECK(rec[1].at("index") == 3);
  CHECK(r.ok == 1);
  CHECK(r.failed == 1);
}

TEST_CASE("batch: synthetic worst-case scenes; a record names the error of a bad name") {
  auto model = dfp::test::load_case("dfp_small");
  std::ostringstream out;
  batch::Options o;
  o.pin = false;
  o.jobs = 2;
  const auto r = batch::run(model, {"worst-case:1", "worst-case:x", "worst-case:2"}, {0, 1, 2}, o, out);
  CHECK(r.ok == 2);
  CHECK(r.failed == 1);
  const auto rec = lines(out.str());
  REQUIRE(rec.size() == 3);
  CHECK(rec[1].at("stage") == "load");
  CHECK(rec[1].at("error") == "worst-case:x: the seed expects an integer in 0 .. 9223372036854775807, got 'x'");
  // Seeds 1 and 2 are different scenes: different plans.
  CHECK(rec[0].at("trajectory") != rec[2].at("trajectory"));
}

TEST_CASE("batch: a plan that fails is recorded at the plan stage") {
  auto model = dfp::test::load_case("dfp_small");
  std::ostringstream out;
  batch::Options o;
  o.pin = false;
  o.plan.steps = 999;  // beyond PlannerOptions::max_steps
  const auto r = batch::run(model, {"worst-case:1", "worst-case:2"}, {0, 1}, o, out);
  CHECK(r.failed == 2);
  for (const auto& rec : lines(out.str())) {
    CHECK(rec.at("stage") == "plan");
    CHECK(rec.at("error").get<std::string>().rfind("plan: steps = 999: expected 1 .. ", 0) == 0);
  }
}
