// The model file's content checksum: XXH3-64 (Debian's libxxhash, used
// header-only) of the weights' bytes, tensor after tensor in
// expected_tensors() order. The writer stores it (weights_xxh3), the loader
// recomputes and compares it, dfp-inspect shows it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

namespace dfp {

class WeightsHash {
 public:
  WeightsHash();
  ~WeightsHash();
  WeightsHash(const WeightsHash&) = delete;
  WeightsHash& operator=(const WeightsHash&) = delete;
  void add(const void* data, std::size_t bytes);
  std::uint64_t digest() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace dfp
