// Every fixed-shape kernel of the build's generated sets (gen_linears.inc,
// written by codegen/dfp-codegen from the same shapes it emits), as a table
// per ISA path: each entry is the kernel itself, instantiated in a unit
// compiled with that path's flags (linears-<isa>.cpp).
#pragma once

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

GenLinears gen_linears_avx512();
GenLinears gen_linears_avx2();
GenLinears gen_linears_neon();

}  // namespace dfp::test
