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

#include "model/io/error.h"
#include "model/io/tensor.h"

namespace dfp::io {

// Whole file into memory ("<path>: cannot open: <strerror>" on failure).
std::vector<std::uint8_t> read_file(const std::string& path);

// torch.save of a state dict (zip archive with <root>/data.pkl and
// <root>/data/<key> storages). The pickle is interpreted by a restricted
// machine that accepts only what torch.save of a state dict emits (see
// pth.cpp); any other global or opcode is an error naming it.
// Returns the state dict: the top-level dict itself, or the one under
// "ema_state_dict" (preferred, as DP's inference code uses EMA weights) or
// "model"; the DDP prefix "module." is stripped from every key. Tensors are
// materialised contiguous (storage offset and strides honoured, shared
// storages allowed).
TensorMap read_pth(const std::string& path);
TensorMap read_pth(const std::uint8_t* data, std::size_t size, const std::string& name);

// safetensors: 8-byte little-endian header length, JSON header, data.
// "module." is stripped as above; "__metadata__" is ignored.
TensorMap read_safetensors(const std::string& path);
TensorMap read_safetensors(const std::uint8_t* data, std::size_t size, const std::string& name);

// NumPy .npz (zip of .npy, stored or deflated). Keys are the member names
// without ".npy" ("scene_0/C" for "scene_0/C.npy"). Arrays of dtypes that
// RawTensor cannot hold (strings '<U', objects 'O', ...) are skipped and
// their keys listed in *skipped when it is given. Fortran-order arrays are
// transposed to C order.
TensorMap read_npz(const std::string& path, std::vector<std::string>* skipped = nullptr);
TensorMap read_npz(const std::uint8_t* data, std::size_t size, const std::string& name,
                   std::vector<std::string>* skipped = nullptr);

// Writes an uncompressed .npz that numpy.load reads (npy format 1.0).
void write_npz(const std::string& path, const TensorMap& arrays);

// The bytes write_npz writes (members sorted by key, stored, npy 1.0 unless a
// header needs 2.0). bf16 has no NumPy dtype and is an error.
std::vector<std::uint8_t> write_npz_bytes(const TensorMap& arrays);

}  // namespace dfp::io
