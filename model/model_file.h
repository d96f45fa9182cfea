// A verified, memory-mapped model file. Nothing in a file is trusted before
// the whole buffer has passed the FlatBuffers verifier and every tensor has
// been checked against what model/ says the architecture needs.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "model/config.h"
#include "model/graph.h"
#include "model/precision.h"

namespace dfp {

struct TensorInfo {
  std::string name;
  std::vector<std::int64_t> shape;
  const char* dtype;       // "f32", "bf16" or "f16"
  const float* data;       // f32: 64-byte aligned, inside the mapping; bf16, f16: nullptr
  std::size_t bytes;
  const std::uint16_t* bf16 = nullptr;  // bf16: the values, 64-byte aligned, inside the mapping
  const std::uint16_t* f16 = nullptr;   // f16: the values (IEEE binary16), likewise
  const void* raw() const {
    return bf16 ? static_cast<const void*>(bf16) : f16 ? static_cast<const void*>(f16) : static_cast<const void*>(data);
  }
};

class ModelFile {
 public:
  // Maps and verifies `path`. Every failure is a dfp::Error starting with the path.
  static std::shared_ptr<const ModelFile> open(const std::string& path);
  // Same checks on bytes in memory (copied into 64-byte aligned storage).
  static std::shared_ptr<const ModelFile> from_bytes(const std::uint8_t* data, std::size_t size,
                                                     const std::string& name);
  ~ModelFile();
  ModelFile(const ModelFile&) = delete;
  ModelFile& operator=(const ModelFile&) = delete;

  const Config& config() const { return config_; }
  const std::vector<BlockDesc>& graph() const { return graph_; }
  const std::vector<TensorInfo>& tensors() const { return tensors_; }
  // The fp32 data of a tensor the loader checked; dfp::Error if absent or
  // stored in bf16 or f16 (tensor_info() has those).
  const float* tensor(const std::string& name) const;
  const TensorInfo& tensor_info(const std::string& name) const;
  std::uint32_t schema_version() const { return schema_version_; }
  // The linear layers' weight type per part (model/precision.h), read from
  // the tensors' dtypes: one type for every gemm_weights() tensor of a part.
  const Precision& precision() const { return precision_; }
  // XXH3-64 of the weights (model/weights_hash.h), verified at load.
  std::uint64_t weights_xxh3() const { return weights_xxh3_; }
  const std::string& producer() const { return producer_; }
  const std::string& name() const { return name_; }
  std::size_t file_size() const { return size_; }

 private:
  ModelFile() = default;
  void load(const std::string& name);

  std::string name_;
  const std::uint8_t* base_ = nullptr;
  std::size_t size_ = 0;
  void* mapping_ = nullptr;        // munmap on destruction, or
  std::uint8_t* owned_ = nullptr;  // free on destruction
  Config config_;
  std::vector<BlockDesc> graph_;
  std::vector<TensorInfo> tensors_;
  std::uint32_t schema_version_ = 0;
  Precision precision_;
  std::uint64_t weights_xxh3_ = 0;
  std::string producer_;
};

}  // namespace dfp
