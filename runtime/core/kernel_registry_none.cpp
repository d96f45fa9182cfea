// The empty registry of a build without generated kernels.
#include "runtime/core/kernel_registry.h"

namespace dfp::gen::detail {
extern const blocks::KernelSet* const kSets[] = {nullptr};
extern const int kSetCount = 0;
}  // namespace dfp::gen::detail
