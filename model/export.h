// From a PyTorch checkpoint (args.json + .pth or .safetensors) to the fp32
// weights of a model file. The readers are in model/io/.
#pragma once

#include <string>
#include <vector>

#include "model/config.h"
#include "model/format.h"
#include "model/io/tensor.h"

namespace dfp {

// Converts the state dict to fp32 (f16 and bf16 widened exactly; anything
// else is an error naming the tensor) and checks it against the architecture.
// Keys the architecture does not use are returned in *ignored.
Weights weights_from_state_dict(const Config& c, const io::TensorMap& sd, const std::string& source,
                                std::vector<std::string>* ignored);

// Reads `weights` by its extension (.pth/.pt/.ckpt: torch.save; .safetensors).
io::TensorMap read_checkpoint(const std::string& weights);

}  // namespace dfp
