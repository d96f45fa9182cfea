// args.json parsing, size validation, the expected tensors of both architectures.
#include <doctest/doctest.h>

#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "model/config.h"
#include "model/graph.h"
#include <dfp/error.h>
#include "tests/common/cases.h"

using namespace dfp;

namespace {

std::string golden_args(const std::string& name) {
  std::ifstream f(test::data(name + "/args.json"));
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string with(const std::string& name, const std::function<void(nlohmann::json&)>& edit) {
  auto j = nlohmann::json::parse(golden_args(name));
  edit(j);
  return j.dump();
}

}  // namespace

TEST_CASE("args.json of both golden cases parses to the documented sizes") {
  Config d = read_args_json(test::data("dfp_small/args.json"));
  CHECK(d.arch == Arch::dfp);
  CHECK(d.hidden_dim == 128);
  CHECK(d.context_tokens() == 61);
  CHECK(d.history_chunks() == 1);
  CHECK(d.future_chunks() == 4);
  CHECK(d.dfp_tokens() == 6);
  CHECK(d.sampler.steps == 10);
  CHECK(d.sampler.cfg_weight == doctest::Approx(0.2));
  CHECK(d.state_normalizer.size() == 1);
  CHECK(d.observation_normalizer.count("lanes") == 1);
  Config p = read_args_json(test::data("dp_small/args.json"));
  CHECK(p.arch == Arch::dp);
  CHECK(p.dp_agents() == 5);
  CHECK(p.state_normalizer.size() == 5);
  CHECK(p.token_dim() == 324);
}

TEST_CASE("expected tensors match the golden checkpoints' key sets and shapes") {
  for (const char* name : {"dfp_small", "dp_small"}) {
    Config c = read_args_json(test::data(std::string(name) + "/args.json"));
    auto sd = io::read_safetensors(test::data(std::string(name) + "/model.safetensors"));
    auto specs = expected_tensors(c);
    CHECK(specs.size() == sd.size());
    std::size_t params = 0;
    for (const auto& s : specs) {
      auto it = sd.find(s.name);
      REQUIRE_MESSAGE(it != sd.end(), s.name);
      CHECK_MESSAGE(it->second.shape == s.shape, s.name);
      params += std::size_t(it->second.numel());
    }
    CHECK(params == (c.arch == Arch::dfp ? 1870736u : 2285188u));  // n_params in case.json
  }
}

TEST_CASE("args.json errors name the key and the expected value") {
  auto err = [](const std::string& text) {
    try {
      parse_args_json(text, "args.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(err(with("dfp_small", [](auto& j) { j.erase("hidden_dim"); })) ==
        "args.json: missing size 'hidden_dim' (expected an integer)");
  CHECK(err(with("dfp_small", [](auto& j) { j["architecture"] = "transformer"; })) ==
        "args.json: unknown architecture 'transformer' (expected 'dfp' or 'dp')");
  CHECK(err(with("dfp_small", [](auto& j) { j["history_len"] = 30; })) ==
        "args.json: history_len = 30 does not divide into chunks of chunk_len = 20");
  CHECK(err(with("dfp_small", [](auto& j) { j["chunk_stride"] = 7; })) ==
        "args.json: future_len = 80 does not divide into chunks: (future_len - chunk_len) = 60 is not a non-negative "
        "multiple of chunk_stride = 7");
  CHECK(err(with("dfp_small", [](auto& j) { j["num_heads"] = 5; })) ==
        "args.json: hidden_dim = 128 is not divisible by num_heads = 5");
  CHECK(err(with("dp_small", [](auto& j) { j["diffusion_model_type"] = "score"; })) ==
        "args.json: diffusion_model_type = \"score\", expected \"x_start\"");
  CHECK(err(with("dp_small", [](auto& j) { j["state_normalizer"]["mean"] = {1, 2, 3}; j["state_normalizer"]["std"] = {1, 2, 3}; })) ==
        "args.json: state_normalizer has 3 values, expected 4 or 20 (5 agents x 4)");
  CHECK(err(with("dfp_small", [](auto& j) { j["observation_normalizer"]["lanes"]["std"][0] = 0; })) ==
        "args.json: observation_normalizer.lanes.std: expected every value > 0, got 0.000000");
  CHECK(err("{not json") .rfind("args.json: not valid JSON", 0) == 0);
  // A key given twice (nlohmann kept the last one silently), at the top or nested.
  const std::string good = golden_args("dfp_small");
  CHECK(err("{\"hidden_dim\": 64, " + good.substr(good.find('{') + 1)) == "args.json: key 'hidden_dim' appears twice");
  CHECK(err(R"({"state_normalizer": {"mean": [1], "mean": [2]}})") ==
        "args.json: key 'mean' appears twice (in 'state_normalizer')");
}

TEST_CASE("the signatures of the default sizes") {
  // The generated kernels' registry key (a new size changes it for every model).
  CHECK(Config{}.signature() == "dfp-D192-H6-E3-L3-A32x21-S5-M70x20-R25x20-F80-h20-c20-s20");
  Config dp;
  dp.arch = Arch::dp;
  CHECK(dp.signature() == "dp-D192-H6-E3-L3-A32x21-S5-M70x20-R25x20-F80-P11");
}

TEST_CASE("overlapping chunks are accepted and counted") {
  Config c = read_args_json(test::data("dfp_small/args.json"));
  c.chunk_stride = 10;
  c.validate();
  CHECK(c.future_chunks() == 7);
  CHECK(c.dfp_tokens() == 9);
}

TEST_CASE("the graph covers every expected tensor") {
  for (Arch a : {Arch::dfp, Arch::dp}) {
    Config c;
    c.arch = a;
    set_default_normalizers(c);
    auto g = build_graph(c);
    // Every tensor's name starts with some block's prefix.
    for (const auto& s : expected_tensors(c)) {
      bool covered = false;
      for (const auto& b : g) covered |= s.name.rfind(b.prefix, 0) == 0;
      CHECK_MESSAGE(covered, s.name);
    }
    CHECK(g.back().kind == BlockKind::final_layer);
  }
}
