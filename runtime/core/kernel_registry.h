// The registry of generated kernel sets (codegen/dfp-codegen): one
// blocks::KernelSet per model signature and ISA path this build generated.
// The session takes the set of its model's signature and the active ISA
// path at construction, or the generic set (runtime/blocks/generic.cpp).
#pragma once

#include <string_view>

#include "runtime/blocks/blocks.h"

namespace dfp::gen {

// The set compiled in for `signature` on the ISA path named `isa`
// (kernels::isa_name), or nullptr.
const blocks::KernelSet* find(std::string_view signature, std::string_view isa);

// Every set compiled into this build (for dfp-inspect and the tests).
struct Registry {
  const blocks::KernelSet* const* sets;
  int count;
};
Registry registry();

}  // namespace dfp::gen
