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
// else is an error naming the tensor), checks it against the architecture
// and every value finite within kMaxAbsWeight (model/values.h: "<source>:
// tensor 'x' value inf at flat index 3 is not finite").
// Keys the architecture does not use are returned in *ignored.
Weights weights_from_state_dict(const Config& c, const io::TensorMap& sd, const std::string& source,
                                std::vector<std::string>* ignored);

// Reads `weights` by its extension (.pth/.pt/.ckpt: torch.save; .safetensors)
// within a budget derived from the file and the model (io::ReadLimits): the
// members it decompresses and the tensors it materialises may take twice the
// file's size plus the model's weights in f64, and 16 MiB. A checkpoint that
// inflates or repeats data beyond that is an error naming the tensor.
io::TensorMap read_checkpoint(const std::string& weights, const Config& c);

}  // namespace dfp
