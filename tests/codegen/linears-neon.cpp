// The fixed-shape kernels of gen_linears.inc for the neon path: this unit is
// compiled with the neon flags (tests/codegen/CMakeLists.txt).
#include "kernels/f32-linear-fixed.h"
#include "tests/codegen/linears.h"

namespace dfp::test {
namespace {

#define DFP_GEN_LINEAR(set, isa, scope, site, rows, M, K, N, MR, NV, a, act, store, ldb) \
  DFP_GEN_LINEAR_##isa(set, scope, site, rows, M, K, N, MR, NV, a, act, store, ldb)
#define DFP_GEN_LINEAR_avx512(...)
#define DFP_GEN_LINEAR_neon(set, scope, site, rows, M, K, N, MR, NV, a, act, store, ldb)                 \
  {#set, "neon", #scope, #site, rows, M, K, N, MR, NV, kernels::ASide::a, kernels::Act::act,                  \
   kernels::Store::store, ldb,                                                                             \
   &kernels::fixed::linear<kernels::arch_neon, kernels::fixed::Linear<M, K, N, MR, NV, kernels::ASide::a,   \
                                                                        kernels::Act::act, kernels::Store::store, ldb>>},
const GenLinear kList[] = {
#include "gen_linears.inc"
    {}};
#undef DFP_GEN_LINEAR

}  // namespace

GenLinears gen_linears_neon() { return {kList, int(sizeof(kList) / sizeof(kList[0])) - 1}; }

}  // namespace dfp::test
