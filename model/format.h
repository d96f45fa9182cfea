// Writing the model file (schema/dfp_model.fbs); model/model_file.h reads and
// verifies it.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "model/config.h"
#include "model/precision.h"

namespace dfp {

// The newest version this code reads and writes. The writer stores the
// oldest version that can read the file: 1 for an all-fp32 model (readable by
// every runtime since version 1), 2 for one with bf16 weights, 3 for one
// with fp16 weights (schema/dfp_model.fbs's history).
inline constexpr std::uint32_t kSchemaVersion = 3;
inline constexpr std::uint32_t kSchemaVersionBf16 = 2;  // the first that stores bf16 tensors
inline constexpr std::uint32_t kSchemaVersionF16 = 3;   // the first that stores fp16 tensors
inline constexpr const char* kFileIdentifier = "DFPM";

// fp32 weights by state-dict name (without "module.").
struct WeightTensor {
  std::vector<std::int64_t> shape;
  std::vector<float> data;
};
using Weights = std::map<std::string, WeightTensor>;

// Checks `w` against expected_tensors(c) — every tensor present with its
// exact shape, no unknown ones unless `ignore_extra` — and returns the
// FlatBuffers model file. dfp::Error names the tensor, the expected and the
// actual shape.
// How the writer lays the file out. The defaults are the only layout the
// loader accepts; tests change them to build the files it must reject.
struct WriteOptions {
  // 0: the oldest version that reads the file (1; 2 with bf16 weights; 3
  // with fp16 weights).
  std::uint32_t schema_version = 0;
  // The linear layers' weights per part (model/precision.h): bf16 stores
  // gemm_weights() of that part rounded to nearest even, fp16 the same
  // (a weight past 65504, the largest fp16, is a dfp::Error naming the
  // tensor and the value), everything else fp32.
  Precision precision;
  int data_alignment = 64;
  // Test-only: every tensor of one byte size points at the data of the first
  // of that size (the format allows it), which keeps a fuzz seed of tiny
  // sizes small (tests/fuzz/make_seeds.cpp passes all-zero weights).
  bool share_data = false;
  // Test-only: false writes no weights_xxh3 (a file the loader refuses).
  bool write_checksum = true;
};
std::vector<std::uint8_t> build_model_file(const Config& c, const Weights& w, const std::string& producer,
                                           std::vector<std::string>* ignored = nullptr,
                                           const WriteOptions& options = {});
void write_model_file(const std::string& path, const std::vector<std::uint8_t>& bytes);

// Seeded, non-degenerate random weights of any sizes: Linear weights
// U(-1/sqrt(in), 1/sqrt(in)) scaled so activations keep unit scale, biases
// small, LayerNorm weight near 1 — and adaLN/gates not zero, so that every
// term of the model shows in the result (a zero-initialised DiT would ignore
// its input). For timing and tests; they plan nonsense trajectories.
Weights random_weights(const Config& c, std::uint64_t seed);

// The normalisers of DP's published configuration (used by --random when no
// args.json is given).
void set_default_normalizers(Config& c);

}  // namespace dfp
