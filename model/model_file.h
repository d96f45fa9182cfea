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

namespace dfp {

struct TensorInfo {
  std::string name;
  std::vector<std::int64_t> shape;
  const char* dtype;       // "f32"
  const float* data;       // 64-byte aligned, inside the mapping
  std::size_t bytes;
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
  // The fp32 data of a tensor the loader checked; dfp::Error if absent.
  const float* tensor(const std::string& name) const;
  const TensorInfo& tensor_info(const std::string& name) const;
  std::uint32_t schema_version() const { return schema_version_; }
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
  std::uint64_t weights_xxh3_ = 0;
  std::string producer_;
};

}  // namespace dfp
