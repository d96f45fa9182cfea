// The size list (include/dfp/sizes.inc) drives every reader and writer of the
// sizes. Each test walks the list, so a size added there is checked here with
// no change to this file: its limits, its round trip through the model file,
// its args.json key, its part of the signature. (dfp-export's --<size> flags
// and dfp-codegen's sizes= are checked for every entry by
// tests/tools/tools_flags.cmake, which reads the same list.)
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "model/config.h"
#include "model/format.h"
#include <dfp/error.h>
#include "model/model_file.h"

using namespace dfp;

namespace {

// Tiny sizes with room to move every size by one in some direction: a DFP
// history of 2 chunks of 2 with stride 1, a DP model with 1 of 3 agents.
Config base(Arch a) {
  Config c;
  c.arch = a;
  c.hidden_dim = 16, c.num_heads = 2, c.encoder_depth = 1, c.decoder_depth = 1;
  c.agent_num = 3, c.time_len = 6, c.static_objects_num = 1;
  c.lane_num = 2, c.lane_len = 3, c.route_num = 2, c.route_len = 2;
  c.future_len = 4;
  c.history_len = 4, c.chunk_len = 2, c.chunk_stride = 1;
  c.predicted_neighbor_num = a == Arch::dp ? 1 : 0;
  c.sampler.steps = 2;
  set_default_normalizers(c);
  c.validate();
  return c;
}

bool valid(const Config& c) {
  try {
    c.validate();
    return true;
  } catch (const Error&) {
    return false;
  }
}

// `c` with size `f` moved to the nearest other value the rest of the sizes allow.
Config moved(const Config& c, const SizeField& f) {
  for (int d = 1; d <= 8; ++d)
    for (int v : {c.*f.member + d, c.*f.member - d}) {
      Config m = c;
      m.*f.member = v;
      if (m.arch == Arch::dp) set_default_normalizers(m);  // one state normaliser per agent
      if (valid(m)) return m;
    }
  FAIL("no valid value near " << c.*f.member << " for size " << f.name);
  return c;
}

std::string error_of(const Config& c) {
  try {
    c.validate();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

nlohmann::json args_json(const Config& c) {
  nlohmann::json j = {{"architecture", arch_name(c.arch)}, {"diffusion_steps", c.sampler.steps}};
  for (const SizeField& f : size_fields()) j[f.name] = c.*f.member;
  j["state_normalizer"] = {{"mean", c.state_normalizer[0].mean}, {"std", c.state_normalizer[0].std}};
  return j;
}

std::string args_error(const nlohmann::json& j) {
  try {
    parse_args_json(j.dump(), "args.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("sizes: the list names every size once, with its default inside its limits") {
  CHECK(size_fields().size() >= 16);
  const Config defaults;
  for (const SizeField& f : size_fields()) {
    CAPTURE(f.name);
    CHECK(find_size(f.name) == &f);
    CHECK(defaults.*f.member == f.dflt);
    CHECK(f.min <= f.dflt);
    CHECK(f.dflt <= f.max);
  }
  CHECK(find_size("hidden") == nullptr);
}

TEST_CASE("sizes: every size outside its limits is an error naming it and the limits") {
  for (Arch a : {Arch::dfp, Arch::dp})
    for (const SizeField& f : size_fields()) {
      CAPTURE(f.name);
      for (int v : {f.min - 1, f.max + 1, -2147483647 - 1, 2147483647}) {
        Config c = base(a);
        c.*f.member = v;
        CHECK(error_of(c) == "size " + std::string(f.name) + " = " + std::to_string(v) + ": expected " +
                                 std::to_string(f.min) + " .. " + std::to_string(f.max));
      }
    }
}

TEST_CASE("sizes: products over their limit and weights over a FlatBuffers buffer are errors") {
  Config c = base(Arch::dfp);
  c.route_num = 1024, c.route_len = 1024;
  CHECK(error_of(c) == "route_num * route_len = 1048576: expected at most 65536 route points");
  c = base(Arch::dfp);
  c.agent_num = 1024, c.time_len = 65;
  CHECK(error_of(c) == "agent_num * time_len = 66560: expected at most 65536 agent steps");
  c = base(Arch::dfp);
  c.lane_num = 512, c.lane_len = 129;
  CHECK(error_of(c) == "lane_num * lane_len = 66048: expected at most 65536 lane points");
  // hidden_dim 4096 is within its limit, but a decoder of 4 DiT blocks of that
  // width holds more than 2 GiB of weights.
  c = base(Arch::dfp);
  c.hidden_dim = 4096, c.num_heads = 16, c.decoder_depth = 4;
  CHECK(error_of(c).rfind("the weights of these sizes need ", 0) == 0);
  CHECK(error_of(c).find("bytes: expected at most 2130706432 (a model file is one FlatBuffers buffer, under 2 GiB)") !=
        std::string::npos);
}

TEST_CASE("sizes: each size survives the model file's writer and reader, and no other size moves with it") {
  for (Arch a : {Arch::dfp, Arch::dp})
    for (const SizeField& f : size_fields()) {
      CAPTURE(arch_name(a));
      CAPTURE(f.name);
      const Config c = moved(base(a), f);
      auto bytes = build_model_file(c, random_weights(c, 1), "test_sizes");
      auto m = ModelFile::from_bytes(bytes.data(), bytes.size(), "m.dfp");
      for (const SizeField& g : size_fields()) CHECK_MESSAGE(m->config().*g.member == c.*g.member, g.name);
    }
}

TEST_CASE("sizes: args.json gives each size by its name; a missing one is an error or its default") {
  for (Arch a : {Arch::dfp, Arch::dp})
    for (const SizeField& f : size_fields()) {
      CAPTURE(arch_name(a));
      CAPTURE(f.name);
      const Config c = moved(base(a), f);
      nlohmann::json j = args_json(c);
      const Config r = parse_args_json(j.dump(), "args.json");
      CHECK(r.*f.member == (f.used_by(a) ? c.*f.member : f.arch == SizeArch::dp ? 0 : Config{}.*f.member));
      j[f.name] = f.max + 1;
      if (f.used_by(a))
        CHECK(args_error(j) == "args.json: size " + std::string(f.name) + " = " + std::to_string(f.max + 1) +
                                   ": expected " + std::to_string(f.min) + " .. " + std::to_string(f.max));
      j.erase(f.name);
      if (f.used_by(a) && f.arch != SizeArch::dfp) {
        CHECK(args_error(j) == "args.json: missing size '" + std::string(f.name) + "' (expected an integer)");
      } else if (f.used_by(a)) {  // DFP's chunking: optional, the list's default (a stride of chunk_len)
        Config d0;
        set_default_normalizers(d0);
        j = args_json(d0);
        j.erase(f.name);
        const Config d = parse_args_json(j.dump(), "args.json");
        CHECK(d.*f.member == (std::string(f.name) == "chunk_stride" ? d.chunk_len : f.dflt));
      }
    }
}

TEST_CASE("sizes: the signature shows exactly the sizes of the model's architecture") {
  for (Arch a : {Arch::dfp, Arch::dp})
    for (const SizeField& f : size_fields()) {
      CAPTURE(arch_name(a));
      CAPTURE(f.name);
      const Config c = base(a);
      CHECK((moved(c, f).signature() != c.signature()) == f.used_by(a));
    }
}
