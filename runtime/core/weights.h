// The weights of a loaded model, bound once at load: every Linear packed
// into the panels the GEMMs read, norms and embeddings pointing into the
// mapped file. Internal to the runtime (not installed).
#pragma once

#include <memory>
#include <vector>

#include "kernels/bf16.h"
#include "kernels/f16.h"
#include "model/precision.h"
#include "runtime/core/arena.h"
#include "runtime/blocks/flow_weights.h"
#include "runtime/blocks/weights.h"

namespace dfp {

class ModelFile;

struct BoundWeights {
  rt::MixerEncoder agents, lanes, route;
  rt::Mlp statics;
  rt::Lin pos_emb;
  std::vector<rt::FusionBlock> fusion;
  rt::Norm fusion_norm;
  rt::Lin t_mlp0, t_mlp2;
  rt::Mlp preproj;
  const float* token_embedding = nullptr;  // DFP pos_embedding [N, D]; DP agent_embedding [2, D]
  std::vector<rt::DitBlock> dit;
  rt::FinalLayer final_layer;
  rt::FpDecoder fp;  // Flow Planner's decoder around its final layer

  std::vector<AlignedFloats> packed;  // storage of every packed W^T

  // The linear layers' weight type per part (the model file's), and, when
  // any is bf16, the path their GEMMs were bound for at load
  // (kernels::bf16_path(): k-pair panels for avx512bf16, the bf16 values as
  // fp32 panels for the emulated path).
  Precision precision;
  kernels::Bf16Path bf16_path = kernels::Bf16Path::emulated;
  int bf16_linears = 0;  // Linears bound with bf16 inputs
  // fp16 likewise (kernels::f16_path(): fp16 panels for fmlal, fp32 panels
  // of the fp16 values for the emulated path).
  kernels::F16Path f16_path = kernels::F16Path::emulated;
  int f16_linears = 0;  // Linears bound with fp16 inputs

  // Walks the model file's graph and binds every block's parameters.
  static std::unique_ptr<BoundWeights> bind(const ModelFile& f);
};

}  // namespace dfp
