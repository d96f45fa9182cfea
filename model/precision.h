// The precision of a model file's linear layers (docs/precision.md): which
// weights `dfp-export --precision` may store in bf16 or fp16, per part of
// the network, and the names of the choices. Everything else stays fp32.
#pragma once

#include <string>
#include <vector>

#include "model/config.h"

namespace dfp {

enum class WeightType { f32, bf16, f16 };
const char* weight_type_name(WeightType t);  // "fp32", "bf16", "fp16"

// The encoder: the stages that run once per plan (agents, static objects,
// lanes, fusion, the route encoder); the decoder: the time embedding and
// the denoiser, which run at every solver step and CFG branch.
enum class Part { encoder, decoder };
const char* part_name(Part p);

struct Precision {
  WeightType encoder = WeightType::f32;
  WeightType decoder = WeightType::f32;
  bool any_bf16() const { return encoder == WeightType::bf16 || decoder == WeightType::bf16; }
  bool any_f16() const { return encoder == WeightType::f16 || decoder == WeightType::f16; }
  bool any_reduced() const { return encoder != WeightType::f32 || decoder != WeightType::f32; }
  WeightType of(Part p) const { return p == Part::encoder ? encoder : decoder; }
  bool operator==(const Precision& o) const { return encoder == o.encoder && decoder == o.decoder; }
};
// "fp32", "bf16", "fp16" (both parts), or per part
// "encoder=bf16,decoder=fp16" (a part not named stays fp32). Anything else is
// a dfp::Error naming the text and the choices.
Precision parse_precision(const std::string& text);
// "fp32", "bf16", "fp16", or "encoder=bf16,decoder=fp32" (what parse_precision reads).
std::string precision_name(const Precision& p);

// The weights a reduced precision applies to: the [N, K] weight of every
// Linear the runtime runs through the packed GEMM (runtime/core/weights.cpp's
// lin()), with the part it belongs to. Not among them (fp32 always): the
// mixers' token MLPs (run with the weights as the left operand), the lanes'
// speed_limit_emb (K = 1, applied in the encoder), biases, norms,
// embeddings.
struct GemmWeight {
  std::string name;
  Part part;
};
std::vector<GemmWeight> gemm_weights(const Config& c);

}  // namespace dfp
