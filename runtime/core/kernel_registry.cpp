#include "runtime/core/kernel_registry.h"

// The registry itself is a generated source (codegen/, -DDFP_KERNEL_MODELS);
// without a generator the build links runtime/core/kernel_registry_none.cpp.
namespace dfp::gen::detail {
extern const blocks::KernelSet* const kSets[];
extern const int kSetCount;
}  // namespace dfp::gen::detail

namespace dfp::gen {

Registry registry() { return {detail::kSets, detail::kSetCount}; }

const blocks::KernelSet* find(std::string_view signature, std::string_view isa) {
  for (int i = 0; i < detail::kSetCount; ++i) {
    const blocks::KernelSet* s = detail::kSets[i];
    if (s && signature == s->signature && isa == s->isa) return s;
  }
  return nullptr;
}

}  // namespace dfp::gen
