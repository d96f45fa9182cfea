#include "model/weights_hash.h"

// The implementation inline in this unit: no library to link.
#define XXH_INLINE_ALL
#include <xxhash.h>

#include <dfp/error.h>

namespace dfp {

struct WeightsHash::State {
  XXH3_state_t st;
};

WeightsHash::WeightsHash() : s_(new State) {
  if (XXH3_64bits_reset(&s_->st) != XXH_OK) throw Error("internal: XXH3_64bits_reset failed");
}

WeightsHash::~WeightsHash() = default;

void WeightsHash::add(const void* data, std::size_t bytes) {
  if (bytes && XXH3_64bits_update(&s_->st, data, bytes) != XXH_OK) throw Error("internal: XXH3_64bits_update failed");
}

std::uint64_t WeightsHash::digest() const { return XXH3_64bits_digest(&s_->st); }

}  // namespace dfp
