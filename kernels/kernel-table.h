// Internal to kernels/: the per-ISA entry points and the table dispatch.cpp
// fills with them. Plain declarations, no xsimd: dispatch.cpp is baseline code.
#pragma once

#include <cstdint>

#include "kernels/isa.h"
#include "kernels/kernels.h"

namespace dfp::kernels {

// Every path of kernels/isa.inc this target compiles provides the same six
// kernels, named <op>__<isa> and defined in kernels/<op>-<isa>.cpp.
#define DFP_DECLARE_KERNELS(isa)                                                                            \
  void f32_gemm__##isa(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y,  \
                       int ldy, int n0, int n1);                                                            \
  void f32_layernorm__##isa(int m, int n, const float* x, int ldx, const float* gamma, const float* beta,   \
                            float eps, const float* shift, const float* scale, int ldm, float* y, int ldy); \
  void f32_vact__##isa(Act act, int n, float* x);                                                           \
  void f32_vexp__##isa(int n, const float* x, float* y);                                                    \
  void f32_softmax__##isa(int n, float* x);                                                                 \
  void f32_attention__##isa(int lq, int lk, int heads, int dh, float scale, const float* q, int ldq,        \
                            const float* k, int ldk, const float* v, int ldv, const std::uint8_t* key_mask, \
                            float* o, int ldo, int h0, int h1, float* scratch);

#define DFP_ISA_PATH(id, name, family, arch, flags) DFP_ISA_BUILT_##family(DFP_DECLARE_KERNELS(id))
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

struct KernelTable {
  decltype(&f32_gemm__scalar) gemm;
  decltype(&f32_layernorm__scalar) layernorm;
  decltype(&f32_vact__scalar) activate;
  decltype(&f32_vexp__scalar) exp;
  decltype(&f32_softmax__scalar) softmax;
  decltype(&f32_attention__scalar) attention;
};

#define DFP_KERNEL_TABLE(isa) \
  KernelTable { f32_gemm__##isa, f32_layernorm__##isa, f32_vact__##isa, f32_vexp__##isa, f32_softmax__##isa, f32_attention__##isa }

}  // namespace dfp::kernels
