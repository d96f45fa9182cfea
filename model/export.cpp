#include "model/export.h"

#include <dfp/error.h>
#include "model/io/readers.h"
#include "model/values.h"

namespace dfp {

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

io::TensorMap read_checkpoint(const std::string& weights, const Config& c) {
  const bool st = ends_with(weights, ".safetensors");
  if (!st && !ends_with(weights, ".pth") && !ends_with(weights, ".pt") && !ends_with(weights, ".ckpt") &&
      !ends_with(weights, ".bin"))
    throw Error(weights + ": unknown weights format (expected .pth, .pt, .ckpt or .safetensors)");
  const std::vector<std::uint8_t> file = io::read_file(weights);
  io::ReadLimits limits;
  limits.max_bytes = 2 * std::uint64_t(file.size()) + 2 * weight_bytes(c) + (std::uint64_t(16) << 20);
  return st ? io::read_safetensors(file.data(), file.size(), weights, limits)
            : io::read_pth(file.data(), file.size(), weights, limits);
}

Weights weights_from_state_dict(const Config& c, const io::TensorMap& sd, const std::string& source,
                                std::vector<std::string>* ignored) {
  // DP builds the route encoder's token projection with lane_len where
  // route_len belongs; say so precisely when the checkpoint disagrees.
  const std::string route = c.arch == Arch::fp ? "model_encoder.route_encoder.token_pre_project.fc1.weight"
                                               : "decoder.decoder.dit.route_encoder.token_pre_project.fc1.weight";
  // Flow Planner's distance bias has one tau per key token and head: its
  // rows count the tokens (FLOW_PLANNER.md 2).
  if (c.arch == Arch::fp && c.decoder_depth > 0) {
    const std::string taus = "model_decoder.dit.blocks.0.joint_attn.gen_taus.weight";
    const std::int64_t want = std::int64_t(c.fp_tokens()) * c.num_heads;
    if (auto it = sd.find(taus); it != sd.end() && it->second.shape.size() == 2 && it->second.shape[0] != want)
      throw Error(source + ": tensor '" + taus + "' has " + std::to_string(it->second.shape[0]) +
                  " rows, but tokens * heads = (" + std::to_string(c.context_tokens()) + " + " +
                  std::to_string(c.fp_chunks()) + ") * " + std::to_string(c.num_heads) + " = " + std::to_string(want));
  }
  if (auto it = sd.find(route); it != sd.end() && it->second.shape.size() == 2 &&
                                it->second.shape[1] != std::int64_t(c.route_num) * c.route_len)
    throw Error(source + ": tensor '" + route + "' takes " + std::to_string(it->second.shape[1]) +
                " inputs, but route_num * route_len = " + std::to_string(c.route_num) + " * " +
                std::to_string(c.route_len) + " = " + std::to_string(c.route_num * c.route_len));
  const auto specs = expected_tensors(c);
  Weights w;
  for (const auto& s : specs) {
    auto it = sd.find(s.name);
    if (it == sd.end())
      throw Error(source + ": missing tensor '" + s.name + "' (expected shape " + io::shape_str(s.shape) + ")");
    const io::RawTensor& t = it->second;
    if (t.dtype != io::DType::f32 && t.dtype != io::DType::f16 && t.dtype != io::DType::bf16)
      throw Error(source + ": tensor '" + s.name + "' has dtype " + io::dtype_name(t.dtype) +
                  ", expected f32, f16 or bf16");
    if (t.shape != s.shape)
      throw Error(source + ": tensor '" + s.name + "' has shape " + io::shape_str(t.shape) + ", expected " +
                  io::shape_str(s.shape));
    WeightTensor& wt = w[s.name] = WeightTensor{t.shape, t.to_f32()};
    check_values(wt.data.data(), wt.data.size(), kMaxAbsWeight, (source + ": tensor '" + s.name + "'").c_str());
  }
  if (ignored)
    for (const auto& [name, t] : sd)
      if (!w.count(name)) ignored->push_back(name);
  return w;
}

}  // namespace dfp
