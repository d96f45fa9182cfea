#include "runtime/generated.h"

// The registry itself is a generated source (codegen/, -DDFP_KERNEL_MODELS);
// without a generator the build links runtime/generated_none.cpp.
extern "C++" {
namespace dfp::gen::detail {
extern const KernelSet* const kSets[];
extern const int kSetCount;
}  // namespace dfp::gen::detail
}

namespace dfp::gen {

Registry registry() { return {detail::kSets, detail::kSetCount}; }

const KernelSet* find(std::string_view signature) {
  for (int i = 0; i < detail::kSetCount; ++i)
    if (detail::kSets[i] && signature == detail::kSets[i]->signature) return detail::kSets[i];
  return nullptr;
}

}  // namespace dfp::gen
