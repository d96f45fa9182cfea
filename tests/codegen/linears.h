// Every fixed-shape kernel of the build's generated sets (gen_linears.inc,
// written by codegen/dfp-codegen from the same shapes it emits), as a table
// per ISA path: each entry is the kernel itself, instantiated in a unit
// compiled with that path's flags (linears.cpp.in, configured per path).
#pragma once

#include "kernels/isa.h"
#include "kernels/kernels.h"

namespace dfp::test {

struct GenLinear {
  const char *set, *isa, *scope, *site;
  int rows, m, k, n, mr, nv;
  kernels::ASide a;
  kernels::Act act;
  kernels::Store store;
  int ldb;
  void (*run)(const kernels::LinearArgs&);
};

struct GenLinears {
  const GenLinear* list;
  int count;
};

// gen_linears_<id>() for each path of kernels/isa.inc the generator emits
// for and this target builds (tests/codegen/linears.cpp.in).
#define DFP_ISA_PATH(id, name, family, arch, flags, lanes, registers, generated) \
  DFP_ISA_SIMD_##family(DFP_ISA_GEN_##generated(GenLinears gen_linears_##id();))
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

}  // namespace dfp::test
