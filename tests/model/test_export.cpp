// Exporter round trips (both architectures, .pth and .safetensors) and the
// checkpoint errors it must give.
#include <doctest/doctest.h>

#include <cstring>

#include "model/export.h"
#include <dfp/error.h>
#include "tests/common/cases.h"

using namespace dfp;

namespace {

void check_round_trip(const std::string& name, const std::string& weights) {
  auto bytes = test::export_case(name, weights);
  auto f = ModelFile::from_bytes(bytes.data(), bytes.size(), name);
  auto sd = read_checkpoint(test::data(name + "/" + weights), f->config());
  REQUIRE(f->tensors().size() == expected_tensors(f->config()).size());
  for (const auto& t : f->tensors()) {
    const io::RawTensor& src = sd.at(t.name);
    REQUIRE(src.dtype == io::DType::f32);
    CHECK(t.shape == src.shape);
    REQUIRE(t.bytes == src.bytes.size());
    CHECK_MESSAGE(std::memcmp(t.data, src.bytes.data(), t.bytes) == 0, t.name);
  }
}

std::string export_error(const Config& c, const io::TensorMap& sd) {
  try {
    weights_from_state_dict(c, sd, "ckpt", nullptr);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("round trip: every tensor byte-equal to the checkpoint's") {
  SUBCASE("dfp from .pth") { check_round_trip("dfp_small", "model.pth"); }
  SUBCASE("dfp from .safetensors") { check_round_trip("dfp_small", "model.safetensors"); }
  SUBCASE("dp from a training checkpoint .pth") { check_round_trip("dp_small", "model_full.pth"); }
  SUBCASE("dp from .safetensors") { check_round_trip("dp_small", "model.safetensors"); }
}

TEST_CASE("the loaded model keeps the checkpoint's sizes, normalisers and sampler defaults") {
  auto bytes = test::export_case("dfp_small");
  auto f = ModelFile::from_bytes(bytes.data(), bytes.size(), "dfp_small");
  Config want = read_args_json(test::data("dfp_small/args.json"));
  const Config& c = f->config();
  CHECK(c.signature() == want.signature());
  CHECK(c.state_normalizer[0].std == want.state_normalizer[0].std);
  CHECK(c.observation_normalizer.at("neighbor_agents_past").mean == want.observation_normalizer.at("neighbor_agents_past").mean);
  CHECK(c.sampler.history_anneal_beta == want.sampler.history_anneal_beta);
  CHECK(f->schema_version() == 1);  // all fp32: the oldest version that reads it (bf16 files: 2, test_precision)
}

TEST_CASE("fp16 and bf16 checkpoints are widened exactly") {
  Config c = read_args_json(test::data("dfp_small/args.json"));
  auto sd = read_checkpoint(test::data("dfp_small/model.safetensors"), c);
  // Re-encode one tensor as bf16 (truncate) and one as f16 (values exactly representable).
  io::RawTensor& b = sd.at("encoder.encoder.pos_emb.weight");
  std::vector<float> v = b.to_f32();
  io::RawTensor bf;
  bf.dtype = io::DType::bf16;
  bf.shape = b.shape;
  std::vector<float> want_bf;
  for (float x : v) {
    std::uint32_t u;
    std::memcpy(&u, &x, 4);
    std::uint16_t h = std::uint16_t(u >> 16);
    bf.bytes.push_back(std::uint8_t(h & 0xff));
    bf.bytes.push_back(std::uint8_t(h >> 8));
    u = std::uint32_t(h) << 16;
    float y;
    std::memcpy(&y, &u, 4);
    want_bf.push_back(y);
  }
  b = bf;
  io::RawTensor& hb = sd.at("encoder.encoder.pos_emb.bias");
  io::RawTensor h;
  h.dtype = io::DType::f16;
  h.shape = hb.shape;
  for (std::int64_t i = 0; i < hb.numel(); ++i) {
    // 0x3c00 = 1.0, 0xc000 = -2.0, 0x3800 = 0.5
    const std::uint16_t bits[] = {0x3c00, 0xc000, 0x3800};
    h.bytes.push_back(std::uint8_t(bits[i % 3] & 0xff));
    h.bytes.push_back(std::uint8_t(bits[i % 3] >> 8));
  }
  hb = h;
  Weights w = weights_from_state_dict(c, sd, "ckpt", nullptr);
  CHECK(w.at("encoder.encoder.pos_emb.weight").data == want_bf);
  const auto& bias = w.at("encoder.encoder.pos_emb.bias").data;
  CHECK(bias[0] == 1.0f);
  CHECK(bias[1] == -2.0f);
  CHECK(bias[2] == 0.5f);
}

TEST_CASE("checkpoint errors name the tensor, the expected and the actual value") {
  Config c = read_args_json(test::data("dfp_small/args.json"));
  auto good = read_checkpoint(test::data("dfp_small/model.safetensors"), c);
  SUBCASE("missing tensor") {
    auto sd = good;
    sd.erase("decoder.decoder.dit.final_layer.proj.4.weight");
    CHECK(export_error(c, sd) ==
          "ckpt: missing tensor 'decoder.decoder.dit.final_layer.proj.4.weight' (expected shape [80, 512])");
  }
  SUBCASE("misshaped tensor") {
    auto sd = good;
    sd.at("encoder.encoder.pos_emb.weight").shape = {7, 128};
    CHECK(export_error(c, sd) ==
          "ckpt: tensor 'encoder.encoder.pos_emb.weight' has shape [7, 128], expected [128, 7]");
  }
  SUBCASE("wrong dtype") {
    auto sd = good;
    auto& t = sd.at("encoder.encoder.pos_emb.bias");
    t.dtype = io::DType::i32;
    CHECK(export_error(c, sd) == "ckpt: tensor 'encoder.encoder.pos_emb.bias' has dtype i32, expected f32, f16 or bf16");
  }
  SUBCASE("route size disagrees with the weights") {
    Config d = c;
    d.route_len = 25;
    CHECK(export_error(d, good) ==
          "ckpt: tensor 'decoder.decoder.dit.route_encoder.token_pre_project.fc1.weight' takes 200 inputs, but "
          "route_num * route_len = 10 * 25 = 250");
  }
  SUBCASE("checkpoint of another architecture") {
    Config d = read_args_json(test::data("dp_small/args.json"));
    CHECK(export_error(d, good) ==
          "ckpt: tensor 'decoder.decoder.dit.preproj.fc1.weight' has shape [512, 80], expected [512, 324]");
  }
  SUBCASE("unknown weights format") {
    CHECK_THROWS_WITH_AS(read_checkpoint("model.onnx", Config{}),
                         "model.onnx: unknown weights format (expected .pth, .pt, .ckpt or .safetensors)", Error);
  }
}

TEST_CASE("random weights of any size export and load") {
  Config c;
  c.hidden_dim = 160, c.num_heads = 5, c.encoder_depth = 2, c.decoder_depth = 2, c.lane_num = 48;
  c.predicted_neighbor_num = 0;
  set_default_normalizers(c);
  Weights w = random_weights(c, 7);
  auto bytes = build_model_file(c, w, "test");
  auto f = ModelFile::from_bytes(bytes.data(), bytes.size(), "random");
  CHECK(f->config().signature() == c.signature());
  // Seeded: the same seed gives the same weights, another seed others.
  CHECK(random_weights(c, 7).at("encoder.encoder.pos_emb.weight").data == w.at("encoder.encoder.pos_emb.weight").data);
  CHECK(random_weights(c, 8).at("encoder.encoder.pos_emb.weight").data != w.at("encoder.encoder.pos_emb.weight").data);
}
