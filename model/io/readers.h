// Readers (and the one writer) of the file formats the project meets:
// PyTorch's torch.save zip, safetensors, NumPy .npz. None of them executes
// anything from the file; every malformed input is a dfp::Error whose message
// starts with the file name and names the entry/key, the expected and the
// actual value.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <dfp/error.h>
#include "model/io/tensor.h"

namespace dfp::io {

// What one read may produce beyond the file it reads: at most `max_bytes`
// in total of members decompressed and tensors copied or materialised,
// checked before anything is allocated or decompressed; beyond it, a
// dfp::Error naming the tensor or member and the sizes. The default covers
// the largest model (include/dfp/sizes.inc) in f64; callers that know the model
// pass what it needs (model/export.cpp, Scene::from_npz).
inline constexpr std::uint64_t kDefaultReadBudget = std::uint64_t(5) << 30;
struct ReadLimits {
  std::uint64_t max_bytes = kDefaultReadBudget;
  // .npz only: the keys to read; the other members are not decompressed
  // (they go to *skipped). Empty: every member.
  std::vector<std::string> only;
};

// Whole file into memory ("<path>: cannot open: <strerror>" on failure; a
// file larger than `max_bytes` is an error before it is read).
std::vector<std::uint8_t> read_file(const std::string& path, std::uint64_t max_bytes = kDefaultReadBudget);

// torch.save of a state dict (zip archive with <root>/data.pkl and
// <root>/data/<key> storages). The pickle is interpreted by a restricted
// machine that accepts only what torch.save of a state dict emits (see
// pth.cpp); any other global or opcode is an error naming it.
// Returns the state dict: the top-level dict itself, or the one under
// "ema_state_dict" (preferred, as DP's inference code uses EMA weights) or
// "model"; the DDP prefix "module." is stripped from every key. Tensors are
// materialised contiguous (storage offset and strides honoured, shared
// storages allowed).
TensorMap read_pth(const std::string& path, const ReadLimits& limits = {});
TensorMap read_pth(const std::uint8_t* data, std::size_t size, const std::string& name,
                   const ReadLimits& limits = {});

// safetensors: 8-byte little-endian header length, JSON header, data.
// "module." is stripped as above; "__metadata__" is ignored; a key given
// twice is an error.
TensorMap read_safetensors(const std::string& path, const ReadLimits& limits = {});
TensorMap read_safetensors(const std::uint8_t* data, std::size_t size, const std::string& name,
                           const ReadLimits& limits = {});

// NumPy .npz (zip of .npy, stored or deflated). Keys are the member names
// without ".npy" ("scene_0/C" for "scene_0/C.npy"). Arrays of dtypes that
// RawTensor cannot hold (strings '<U', objects 'O', ...) are skipped and
// their keys listed in *skipped when it is given. Fortran-order arrays are
// transposed to C order.
TensorMap read_npz(const std::string& path, std::vector<std::string>* skipped = nullptr,
                   const ReadLimits& limits = {});
TensorMap read_npz(const std::uint8_t* data, std::size_t size, const std::string& name,
                   std::vector<std::string>* skipped = nullptr, const ReadLimits& limits = {});

// Writes an uncompressed .npz that numpy.load reads (npy format 1.0).
void write_npz(const std::string& path, const TensorMap& arrays);

// The bytes write_npz writes (members sorted by key, stored, npy 1.0 unless a
// header needs 2.0). bf16 has no NumPy dtype and is an error.
std::vector<std::uint8_t> write_npz_bytes(const TensorMap& arrays);

}  // namespace dfp::io
