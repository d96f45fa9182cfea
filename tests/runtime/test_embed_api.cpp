// What an embedder meets before the first plan: a file that is not a model
// file says to run dfp-export, the library writes nothing to stderr and hands
// its one message to the log handler, Model::from_bytes loads from memory.
#include <doctest/doctest.h>

#include "kernels/kernels.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "model/format.h"
#include "tests/common/cases.h"

using namespace dfp;

namespace {

std::string load_error(const std::string& path) {
  try {
    (void)Model::load(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

// A model of sizes no build generates kernels for (hidden_dim 48).
std::shared_ptr<const Model> generic_only_model() {
  Config c;
  c.hidden_dim = 48, c.num_heads = 2, c.encoder_depth = 1, c.decoder_depth = 1;
  c.agent_num = 3, c.lane_num = 4, c.route_num = 2, c.static_objects_num = 1;
  set_default_normalizers(c);
  c.validate();
  const auto bytes = build_model_file(c, random_weights(c, 5), "test_embed_api");
  return Model::from_bytes(bytes.data(), bytes.size(), "generic-only");
}

struct Logged {
  std::vector<std::string> messages;
  std::vector<LogLevel> levels;
};

void record(LogLevel level, const char* message, void* user) {
  auto& l = *static_cast<Logged*>(user);
  l.levels.push_back(level);
  l.messages.emplace_back(message);
}

// What the process wrote on fd 2 while `f` ran.
template <class F>
std::string stderr_of(F&& f) {
  std::fflush(stderr);
  char path[] = "/tmp/dfp-stderr-XXXXXX";
  const int fd = mkstemp(path);
  REQUIRE(fd >= 0);
  const int saved = dup(2);
  dup2(fd, 2);
  f();
  std::fflush(stderr);
  dup2(saved, 2);
  close(saved);
  close(fd);
  std::ifstream in(path);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::remove(path);
  return s;
}

}  // namespace

TEST_CASE("a checkpoint, an args.json or a scene given as a model file says to run dfp-export") {
  const std::string advice =
      ": convert a checkpoint with `dfp-export --args args.json --weights "
      "model.pth|model.safetensors -o model.dfp` and load model.dfp";
  for (const auto& [file, what] : std::vector<std::pair<std::string, std::string>>{
           {"dfp_small/model.safetensors", "a safetensors checkpoint"},
           {"dfp_small/args.json", "a JSON file (DP's args.json?)"},
           {"dfp_small/model.pth", "a zip archive (a PyTorch .pth checkpoint, or a NumPy .npz scene)"},
           {"dfp_small/scene_0.npz", "a zip archive (a PyTorch .pth checkpoint, or a NumPy .npz scene)"}}) {
    CAPTURE(file);
    const std::string e = load_error(test::data(file));
    CHECK(e.rfind(test::data(file) + ": ", 0) == 0);  // the loader's own message first
    CHECK(e.find("; it looks like " + what + advice) != std::string::npos);
  }
  // A missing file gets no advice.
  CHECK(load_error("/nonexistent.dfp") == "/nonexistent.dfp: cannot open: No such file or directory");
}

TEST_CASE("the library writes nothing to stderr; its message goes to the log handler, once per signature") {
  auto model = generic_only_model();
  const std::string quiet = stderr_of([&] { Planner p(model); });
  CHECK(quiet == "");
  // Said once per signature and process: the first planner above said it
  // (to nobody); a fresh signature says it to the handler.
  Config c = model->config();
  c.hidden_dim = 40;
  set_default_normalizers(c);
  const auto bytes = build_model_file(c, random_weights(c, 6), "test_embed_api");
  auto other = Model::from_bytes(bytes.data(), bytes.size(), "generic-only-2");
  Logged log;
  set_log_handler(record, &log);
  const std::string said = stderr_of([&] {
    Planner a(other);
    Planner b(other);
  });
  set_log_handler(nullptr);
  CHECK(said == "");
  REQUIRE(log.messages.size() == 1);
  CHECK(log.levels[0] == LogLevel::info);
  CHECK(log.messages[0] == "no generated kernels for " + c.signature() + " on the " +
                               kernels::isa_name(kernels::active_isa()) + " path in this build; running the generic path");
  // Without a handler nothing is called.
  Planner after(model);
  CHECK(log.messages.size() == 1);
}

TEST_CASE("Model::from_bytes runs the loader's checks on memory and reports the schema") {
  const auto bytes = test::export_case("dfp_small");
  auto m = Model::from_bytes(bytes.data(), bytes.size(), "in-memory");
  CHECK(m->config().signature() == test::load_case("dfp_small")->config().signature());
  CHECK(m->schema_version() >= 1);
  CHECK(m->producer() == "test");
  std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + 100);
  CHECK_THROWS_AS(Model::from_bytes(cut.data(), cut.size(), "cut"), Error);
  CHECK_THROWS_WITH_AS(Model::from_bytes(nullptr, 10, "null"), "null: no data for 10 bytes", Error);
}

TEST_CASE("a model with more static objects than agents and lanes plans (the encoders' item buffers)") {
  for (Arch arch : {Arch::dfp, Arch::dp}) {
    Config c;
    c.arch = arch;
    c.hidden_dim = 32, c.num_heads = 2, c.encoder_depth = 1, c.decoder_depth = 1;
    c.agent_num = 4, c.lane_num = 3, c.route_num = 1, c.static_objects_num = 7;
    if (arch == Arch::dp) c.predicted_neighbor_num = 3;
    set_default_normalizers(c);
    c.validate();
    const auto bytes = build_model_file(c, random_weights(c, 8), "test_embed_api");
    auto m = Model::from_bytes(bytes.data(), bytes.size(), "many-statics");
    Planner p(m);
    const Plan plan = p.plan(Scene::worst_case(c));
    CHECK(plan.ego.size() == std::size_t(c.future_len));
    CHECK(std::isfinite(plan.ego.back().x));
  }
}
