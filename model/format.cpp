#include "model/format.h"

#include <cmath>
#include <cstdio>
#include <fstream>

#include "model/graph.h"
#include <dfp/error.h>
#include "kernels/bf16.h"
#include "kernels/f16.h"
#include "model/io/tensor.h"
#include "model/values.h"
#include "model/weights_hash.h"
#include "schema/dfp_model_generated.h"

namespace dfp {

namespace {

flatbuffers::Offset<fb::Normalizer> normalizer(flatbuffers::FlatBufferBuilder& b, const std::string& key,
                                               const Normalizer& n) {
  return fb::CreateNormalizerDirect(b, key.c_str(), &n.mean, &n.std);
}

}  // namespace

std::vector<std::uint8_t> build_model_file(const Config& c, const Weights& w, const std::string& producer,
                                           std::vector<std::string>* ignored, const WriteOptions& options) {
  c.validate();
  const auto specs = expected_tensors(c);
  std::map<std::string, const TensorSpec*> by_name;
  for (auto& s : specs) by_name[s.name] = &s;
  for (auto& s : specs) {
    auto it = w.find(s.name);
    if (it == w.end())
      throw Error("missing tensor '" + s.name + "' (expected shape " + io::shape_str(s.shape) + ")");
    if (it->second.shape != s.shape)
      throw Error("tensor '" + s.name + "' has shape " + io::shape_str(it->second.shape) + ", expected " +
                  io::shape_str(s.shape));
    std::size_t numel = 1;
    for (auto d : s.shape) numel *= std::size_t(d);
    if (it->second.data.size() != numel)
      throw Error("tensor '" + s.name + "' holds " + std::to_string(it->second.data.size()) + " values, expected " +
                  std::to_string(numel));
  }
  for (auto& [name, t] : w)
    if (!by_name.count(name)) {
      if (!ignored)
        throw Error("unexpected tensor '" + name + "' " + io::shape_str(t.shape) + " (not part of a " +
                    arch_name(c.arch) + " model of these sizes)");
      ignored->push_back(name);
    }

  flatbuffers::FlatBufferBuilder b(std::size_t(64) << 20);
  b.ForceDefaults(true);  // every scalar stored, so tools and tests can read and patch it in place
  // Tensors: data vectors first (force_align 64), sorted by name for lookup.
  std::vector<flatbuffers::Offset<fb::Tensor>> tensors;
  struct Stored {
    flatbuffers::Offset<flatbuffers::Vector<std::uint8_t>> data;
    const float* values;
  };
  std::map<std::size_t, Stored> data_of_size;  // share_data: the first fp32 tensor of each byte size
  WeightsHash hash;                            // of the data as stored
  // The weights stored in bf16 or fp16 (options.precision), rounded to
  // nearest even; an fp16 weight past the largest fp16 is an error.
  std::map<std::string, WeightType> reduced;
  for (const GemmWeight& g : gemm_weights(c))
    if (options.precision.of(g.part) != WeightType::f32) reduced.emplace(g.name, options.precision.of(g.part));
  std::vector<std::uint16_t> half;
  for (auto& s : specs) {
    const auto& t = w.at(s.name);
    const auto red = reduced.find(s.name);
    if (red != reduced.end()) {
      const bool f16 = red->second == WeightType::f16;
      half.resize(t.data.size());
      for (std::size_t i = 0; i < half.size(); ++i) {
        if (f16 && !(std::fabs(t.data[i]) <= kernels::kF16Max))
          throw Error("tensor '" + s.name + "' value " + value_text(t.data[i]) + " at flat index " +
                      std::to_string(i) + " is outside the fp16 range (largest 65504): export it as fp32 or bf16");
        half[i] = f16 ? kernels::f16_from_float(t.data[i]) : kernels::bf16_from_float(t.data[i]);
      }
      const std::size_t bytes = half.size() * 2;
      b.ForceVectorAlignment(bytes, 1, std::size_t(options.data_alignment));
      const auto data = b.CreateVector(reinterpret_cast<const std::uint8_t*>(half.data()), bytes);
      hash.add(half.data(), bytes);
      auto shape = b.CreateVector(s.shape);
      auto name = b.CreateString(s.name);
      tensors.push_back(fb::CreateTensor(b, name, shape, f16 ? fb::DType::F16 : fb::DType::BF16, data));
      continue;
    }
    const std::size_t bytes = t.data.size() * 4;
    auto it = data_of_size.find(bytes);
    if (!options.share_data || it == data_of_size.end()) {
      b.ForceVectorAlignment(bytes, 1, std::size_t(options.data_alignment));
      it = data_of_size.insert_or_assign(bytes, Stored{b.CreateVector(reinterpret_cast<const std::uint8_t*>(t.data.data()), bytes),
                                                       t.data.data()}).first;
    }
    const auto data = it->second.data;
    hash.add(it->second.values, bytes);
    auto shape = b.CreateVector(s.shape);
    auto name = b.CreateString(s.name);
    tensors.push_back(fb::CreateTensor(b, name, shape, fb::DType::F32, data));
  }
  auto tensor_vec = b.CreateVectorOfSortedTables(&tensors);

  fb::SizesBuilder sb(b);
#define DFP_SIZE(name, ...) sb.add_##name(c.name);
#include <dfp/sizes.inc>
  auto sizes = sb.Finish();

  std::vector<flatbuffers::Offset<fb::Normalizer>> state, obs;
  for (std::size_t i = 0; i < c.state_normalizer.size(); ++i)
    state.push_back(normalizer(b, c.arch != Arch::dp ? "ego" : "agent_" + std::to_string(i), c.state_normalizer[i]));
  for (auto& [key, n] : c.observation_normalizer) obs.push_back(normalizer(b, key, n));
  auto state_vec = b.CreateVector(state);
  auto obs_vec = b.CreateVectorOfSortedTables(&obs);

  const SamplerDefaults& sd = c.sampler;
  auto sampler = fb::CreateSamplerDefaults(b, sd.steps, sd.cfg_weight, sd.history_anneal_beta, sd.init_noise_std, sd.t_0,
                                           sd.t_max, std::uint8_t(sd.ode_method), std::uint8_t(sd.assembly),
                                           std::uint8_t(sd.cfg_drop), sd.cfg_neighbor_num, sd.obs_normalized);

  std::vector<flatbuffers::Offset<fb::Block>> blocks;
  for (const auto& blk : build_graph(c)) {
    std::vector<flatbuffers::Offset<fb::Op>> ops;
    for (const auto& op : blk.ops)
      ops.push_back(fb::CreateOpDirect(b, fb::OpKind(op.kind), op.param.c_str(), &op.dims));
    blocks.push_back(fb::CreateBlockDirect(b, blk.name.c_str(), fb::Stage(blk.stage), fb::BlockKind(blk.kind),
                                           blk.prefix.c_str(), blk.tokens, blk.width, blk.hidden, blk.out, blk.heads,
                                           fb::Activation(blk.activation), &ops));
  }
  auto graph = fb::CreateGraphDirect(b, &blocks);

  auto producer_str = b.CreateString(producer);
  auto signature_str = b.CreateString(c.signature());
  fb::ModelBuilder mb(b);
  mb.add_schema_version(options.schema_version ? options.schema_version
                                                : options.precision.any_f16() ? kSchemaVersionF16
                                                : reduced.empty()             ? 1u
                                                                              : kSchemaVersionBf16);
  mb.add_architecture(c.arch == Arch::dfp  ? fb::Architecture::DFP
                      : c.arch == Arch::dp ? fb::Architecture::DP
                                           : fb::Architecture::FP);
  mb.add_sizes(sizes);
  mb.add_state_normalizer(state_vec);
  mb.add_observation_normalizer(obs_vec);
  mb.add_sampler(sampler);
  mb.add_tensors(tensor_vec);
  mb.add_graph(graph);
  mb.add_producer(producer_str);
  mb.add_signature(signature_str);
  if (options.write_checksum) mb.add_weights_xxh3(hash.digest());
  auto model = mb.Finish();
  fb::FinishModelBuffer(b, model);
  // Pad the buffer to a multiple of 64 so that the data, aligned relative to
  // the buffer's end, is aligned relative to its (page-aligned) start.
  const std::uint8_t* p = b.GetBufferPointer();
  std::vector<std::uint8_t> out(p, p + b.GetSize());
  if (options.data_alignment == 64 && out.size() % 64 != 0) throw Error("internal: model buffer size " + std::to_string(out.size()) + " not 64-aligned");
  return out;
}

void write_model_file(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw Error(path + ": cannot open for writing");
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    if (!f) throw Error(path + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw Error(path + ": cannot rename " + tmp + " into place");
}

namespace {

// splitmix64: a tiny, portable generator, so a seed gives the same weights on
// every platform and standard library.
struct Rng {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0) * 2.0 - 1.0; }  // [-1, 1)
};

bool ends_with(const std::string& s, const char* suffix) {
  const std::size_t n = std::char_traits<char>::length(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

}  // namespace

Weights random_weights(const Config& c, std::uint64_t seed) {
  Weights w;
  Rng rng{seed * 0x2545F4914F6CDD1Dull + 1};
  // LayerNorm parameters are the 1-D weights/biases whose sibling is a norm:
  // recognised by name, as the shapes alone do not tell a norm from a bias.
  auto is_norm = [](const std::string& n) {
    return (n.find("norm") != std::string::npos && n.find("to_cond") == std::string::npos) ||
           n.find("proj.0.") != std::string::npos || n.find("proj.3.") != std::string::npos;
  };
  const bool fp = c.arch == Arch::fp;
  for (const auto& s : expected_tensors(c)) {
    WeightTensor t;
    t.shape = s.shape;
    std::size_t numel = 1;
    for (auto d : s.shape) numel *= std::size_t(d);
    t.data.resize(numel);
    const bool norm = is_norm(s.name);
    const bool weight = ends_with(s.name, "weight") || ends_with(s.name, "in_proj_weight");
    double scale;
    double offset = 0.0;
    if (norm && ends_with(s.name, "weight")) {
      scale = 0.1, offset = 1.0;
    } else if (norm || !weight) {
      scale = 0.1;  // biases and norm shifts
    } else if (s.shape.size() == 2 && !ends_with(s.name, "embedding.weight") &&
               !ends_with(s.name, "unknown_speed_emb.weight")) {
      // Uniform with unit output variance for unit input: a = sqrt(3 / fan_in).
      scale = std::sqrt(3.0 / double(s.shape[1]));
      if (s.name.find("adaLN_modulation") != std::string::npos) scale *= 0.5;
    } else {
      scale = 0.5;  // embeddings
    }
    if (fp && ends_with(s.name, ".g")) scale = 0.1, offset = 1.0;  // Flow Planner's RMSNorm gain
    for (auto& v : t.data) v = float(offset + scale * rng.uniform());
    if (fp && (s.name.find("to_cond.1.") != std::string::npos || s.name.find("modalities_gate_proj") != std::string::npos)) {
      // Flow Planner's adaptive LayerNorm (gamma, beta) and gates: small
      // weights, gamma and the gates near 1 (its initialisation is weights 0,
      // gamma and the gates 1).
      const bool bias = ends_with(s.name, "bias");
      const std::size_t half = t.data.size() / 2;
      for (std::size_t i = 0; i < t.data.size(); ++i) {
        t.data[i] *= 0.25f;
        if (bias && (i < half || s.name.find("modalities_gate_proj") != std::string::npos)) t.data[i] += 0.75f;
      }
    }
    if (fp && ends_with(s.name, "action_pe")) {
      // The fixed_sin buffer: sin / cos of p_j * 100^(-2i/D), p_j = j (L - O) + L / 2.
      const int D = c.hidden_dim;
      for (int j = 0; j < int(s.shape[0]); ++j)
        for (int i = 0; 2 * i < D; ++i) {
          const double p = double(j) * (c.action_len - c.action_overlap) + c.action_len / 2.0;
          const double a = p * std::exp(-std::log(kFpActionPeBase) * (2.0 * i) / D);
          t.data[std::size_t(j) * D + 2 * i] = float(std::sin(a));
          if (2 * i + 1 < D) t.data[std::size_t(j) * D + 2 * i + 1] = float(std::cos(a));
        }
    }
    w.emplace(s.name, std::move(t));
  }
  return w;
}

void set_default_normalizers(Config& c) {
  // DP-style statistics: positions around 10 m ahead with a 20 m spread,
  // unit-scale headings and one-hots. Real checkpoints bring their own.
  auto stats = [](int n, std::initializer_list<float> mean, std::initializer_list<float> std) {
    Normalizer r;
    r.mean.assign(std::size_t(n), 0.0f);
    r.std.assign(std::size_t(n), 1.0f);
    std::copy(mean.begin(), mean.end(), r.mean.begin());
    std::copy(std.begin(), std.end(), r.std.begin());
    return r;
  };
  const Normalizer state = stats(4, {10, 0, 0, 0}, {20, 20, 1, 1});
  c.state_normalizer.assign(c.arch == Arch::dp ? std::size_t(c.dp_agents()) : 1, state);
  c.observation_normalizer.clear();
  c.observation_normalizer["ego_current_state"] = stats(kEgoFeatures, {10}, {20, 20, 1, 1, 20, 20, 20, 20});
  c.observation_normalizer["neighbor_agents_past"] = stats(kAgentFeatures, {10}, {20, 20, 1, 1, 20, 20, 20, 20});
  c.observation_normalizer["static_objects"] = stats(kStaticFeatures, {10}, {20, 20, 1, 1, 20, 20});
  c.observation_normalizer["lanes"] = stats(kLaneFeatures, {10}, {20, 20, 20, 20, 20, 20, 20, 20});
  c.observation_normalizer["lanes_speed_limit"] = stats(1, {0}, {20});
  c.observation_normalizer["route_lanes"] = stats(kLaneFeatures, {10}, {20, 20, 20, 20, 20, 20, 20, 20});
  if (c.arch == Arch::fp) c.observation_normalizer.erase("ego_current_state");  // Flow Planner reads no ego key
}

}  // namespace dfp
