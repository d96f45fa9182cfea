// Every bad model file gets its exact error, never a crash.
#include <doctest/doctest.h>

#include <cstring>
#include <fstream>

#include <dfp/error.h>
#include "schema/dfp_model_generated.h"
#include "tests/common/cases.h"

using namespace dfp;

namespace {

const std::vector<std::uint8_t>& good() {
  static const auto bytes = test::export_case("dfp_small");
  return bytes;
}

std::string load_error(const std::vector<std::uint8_t>& bytes) {
  try {
    ModelFile::from_bytes(bytes.data(), bytes.size(), "m.dfp");
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

fb::Tensor* find_tensor(std::vector<std::uint8_t>& bytes, const std::string& name) {
  auto* m = fb::GetMutableModel(bytes.data());
  for (std::size_t i = 0; i < m->tensors()->size(); ++i) {
    auto* t = m->mutable_tensors()->GetMutableObject(flatbuffers::uoffset_t(i));
    if (t->name()->str() == name) return t;
  }
  FAIL("no tensor " << name);
  return nullptr;
}

}  // namespace

TEST_CASE("a good file loads from memory and from disk") {
  CHECK(load_error(good()) == "no error");
  const std::string path = std::string(DFP_BINARY_DIR) + "/test_loader_good.dfp";
  write_model_file(path, good());
  auto f = ModelFile::open(path);
  CHECK(f->config().arch == Arch::dfp);
  CHECK(f->tensors().size() == expected_tensors(f->config()).size());
  for (const auto& t : f->tensors()) CHECK(reinterpret_cast<std::uintptr_t>(t.data) % 64 == 0);
}

TEST_CASE("missing file") {
  CHECK_THROWS_WITH_AS(ModelFile::open("/nonexistent/m.dfp"), "/nonexistent/m.dfp: cannot open: No such file or directory",
                       Error);
}

TEST_CASE("truncated file") {
  auto b = good();
  std::vector<std::uint8_t> tiny(b.begin(), b.begin() + 4);
  CHECK(load_error(tiny) == "m.dfp: truncated: 4 bytes, expected at least 8 (a FlatBuffers header)");
  std::vector<std::uint8_t> half(b.begin(), b.begin() + std::ptrdiff_t(b.size() / 2));
  CHECK(load_error(half) == "m.dfp: corrupt or truncated model file (" + std::to_string(half.size()) +
                                " bytes): FlatBuffers verification failed");
}

TEST_CASE("wrong identifier") {
  auto b = good();
  std::memcpy(b.data() + 4, "TFL3", 4);
  CHECK(load_error(b) == "m.dfp: wrong file identifier 'TFL3', expected 'DFPM' (not a dfp model file)");
}

TEST_CASE("newer schema version") {
  auto b = good();
  REQUIRE(fb::GetMutableModel(b.data())->mutate_schema_version(kSchemaVersion + 1));
  CHECK(load_error(b) == "m.dfp: schema version 4 is newer than this runtime reads (3); upgrade the runtime or "
                         "re-export with this dfp-export");
}

TEST_CASE("unknown architecture") {
  auto b = good();
  REQUIRE(fb::GetMutableModel(b.data())->mutate_architecture(fb::Architecture(7)));
  CHECK(load_error(b) == "m.dfp: unknown architecture 7 (expected 0 = DFP, 1 = DP or 2 = FP)");
}

TEST_CASE("sizes that do not divide into chunks") {
  auto b = good();
  REQUIRE(fb::GetMutableModel(b.data())->mutable_sizes()->mutate_chunk_stride(7));
  CHECK(load_error(b) == "m.dfp: future_len = 80 does not divide into chunks: (future_len - chunk_len) = 60 is not a "
                         "non-negative multiple of chunk_stride = 7");
}

TEST_CASE("missing tensor") {
  auto b = good();
  auto* t = find_tensor(b, "encoder.encoder.pos_emb.bias");
  // Rename in place: 'bias' -> 'biaz'.
  const_cast<char*>(t->name()->c_str())[t->name()->size() - 1] = 'z';
  CHECK(load_error(b) == "m.dfp: missing tensor 'encoder.encoder.pos_emb.bias' (expected shape [128], f32)");
}

TEST_CASE("unexpected tensor") {
  // A file with every expected tensor and one more: rename an expected one
  // to an unknown name *and* keep the expected set complete is impossible by
  // patching, so build it with the writer's ignore list turned off.
  Config c = read_args_json(test::data("dfp_small/args.json"));
  auto sd = read_checkpoint(test::data("dfp_small/model.safetensors"), c);
  Weights w = weights_from_state_dict(c, sd, "ckpt", nullptr);
  w["extra.weight"] = WeightTensor{{2}, {1.0f, 2.0f}};
  CHECK_THROWS_WITH_AS(build_model_file(c, w, "test"),
                       "unexpected tensor 'extra.weight' [2] (not part of a dfp model of these sizes)", Error);
}

TEST_CASE("misshaped tensor") {
  auto b = good();
  auto* t = find_tensor(b, "encoder.encoder.pos_emb.weight");
  t->mutable_shape()->Mutate(0, 64);
  CHECK(load_error(b) == "m.dfp: tensor 'encoder.encoder.pos_emb.weight' has shape [64, 7], expected [128, 7]");
}

TEST_CASE("wrong dtype") {
  auto b = good();
  auto* t = find_tensor(b, "encoder.encoder.pos_emb.weight");
  REQUIRE(t->mutate_dtype(fb::DType::F16));
  CHECK(load_error(b) ==
        "m.dfp: tensor 'encoder.encoder.pos_emb.weight' is f16 in a schema version 1 file (f16 tensors need version 3)");
  auto c = good();
  REQUIRE(find_tensor(c, "encoder.encoder.pos_emb.bias")->mutate_dtype(fb::DType::F16));
  CHECK(load_error(c) ==
        "m.dfp: tensor 'encoder.encoder.pos_emb.bias' has dtype f16, expected f32 (only the linear layers' weights may be bf16 or f16)");
}

TEST_CASE("tensor data of the wrong size") {
  auto b = good();
  auto* t = find_tensor(b, "encoder.encoder.pos_emb.bias");
  // Shrink the data vector's length prefix: still inside the buffer.
  auto* len = const_cast<flatbuffers::uoffset_t*>(reinterpret_cast<const flatbuffers::uoffset_t*>(t->data()->data()) - 1);
  *len = 500;
  CHECK(load_error(b) ==
        "m.dfp: tensor 'encoder.encoder.pos_emb.bias' holds 500 bytes, expected 512 (shape [128] x 4 bytes)");
}

TEST_CASE("out-of-bounds data") {
  auto b = good();
  auto* t = find_tensor(b, "encoder.encoder.pos_emb.bias");
  auto* len = const_cast<flatbuffers::uoffset_t*>(reinterpret_cast<const flatbuffers::uoffset_t*>(t->data()->data()) - 1);
  *len = 0x7fffff00u;
  CHECK(load_error(b) == "m.dfp: corrupt or truncated model file (" + std::to_string(b.size()) +
                             " bytes): FlatBuffers verification failed");
}

TEST_CASE("misaligned data") {
  Config c = read_args_json(test::data("dfp_small/args.json"));
  auto sd = read_checkpoint(test::data("dfp_small/model.safetensors"), c);
  Weights w = weights_from_state_dict(c, sd, "ckpt", nullptr);
  WriteOptions o;
  o.data_alignment = 4;
  auto b = build_model_file(c, w, "test", nullptr, o);
  const std::string e = load_error(b);
  CHECK(e.rfind("m.dfp: tensor '", 0) == 0);
  CHECK(e.find("' data at offset ") != std::string::npos);
  CHECK(e.find(" is not 64-byte aligned") == e.size() - std::strlen(" is not 64-byte aligned"));
}

TEST_CASE("corrupted bytes anywhere never crash the loader") {
  // Flip bytes at many positions; every outcome is a load or a dfp::Error.
  // Flips land in weight data too (the checksum's error): the errors must
  // all be the loader's own, naming the file. A tiny model (D 16, 0.9 MB):
  // more of the flips land in the metadata than in dfp_small's 7.5 MB, and
  // each load's copy of the file costs nothing (997 copies of dfp_small took
  // 40-60 s of page faults on a shared VM).
  Config c = read_args_json(test::data("dfp_small/args.json"));
  c.hidden_dim = 16, c.num_heads = 2, c.encoder_depth = 1, c.decoder_depth = 1;
  c.agent_num = 2, c.lane_num = 2, c.route_num = 1, c.static_objects_num = 1;
  std::vector<std::uint8_t> b = build_model_file(c, random_weights(c, 3), "test");
  CHECK(load_error(b) == "no error");
  int errors = 0;
  for (std::size_t pos = 0; pos < b.size(); pos += b.size() / 997 + 1) {
    b[pos] ^= 0xA5;
    const std::string e = load_error(b);
    b[pos] ^= 0xA5;
    if (e == "no error") continue;
    ++errors;
    CHECK_MESSAGE(e.rfind("m.dfp: ", 0) == 0, e);
  }
  // The header and the metadata tail are covered by the sampled positions.
  CHECK(errors > 0);
  MESSAGE(errors << " of the flips of a " << b.size() << "-byte file are errors");
}
