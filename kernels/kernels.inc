// The kernels every ISA path of kernels/isa.inc provides, one entry each: the
// one list that the per-path declarations and the dispatch table
// (kernels/kernel-table.h), the dispatching functions of kernels/kernels.h
// (kernels/dispatch.cpp) and kernels/CMakeLists.txt (the unit <unit>-<isa>.cpp of each
// entry for each path: generated from kernel-unit.cpp.in on the xsimd paths) expand.
//
//   X(a, op, name, unit, (parameters), (arguments))
//     op    the per-path function is op__<isa>, defined in the unit <unit>-<isa>.cpp
//     name  the dispatching function kernels::name (kernels/kernels.h) and the
//           KernelTable member
// `a` is passed through for the expander (say, the ISA id). Adding a kernel:
// one entry here, its declaration in kernels/kernels.h, its template header and the
// scalar unit; the xsimd paths' units are generated (docs/isa.md has the recipe).
//
// kernels/CMakeLists.txt reads this file with a regular expression: one entry
// per line, "X(a, op, name, unit, (parameters), (arguments))", no nested parentheses.
#define DFP_KERNELS(X, a)                                                                                       \
X(a, f32_gemm, gemm, f32-gemm, (int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy, int n0, int n1), (m, x, ldx, w, e, y, ldy, n0, n1)) \
X(a, f32_layernorm, layernorm, f32-layernorm, (int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps, const float* shift, const float* scale, int ldm, float* y, int ldy), (m, n, x, ldx, gamma, beta, eps, shift, scale, ldm, y, ldy)) \
X(a, f32_vact, activate, f32-vact, (Act act, int n, float* x), (act, n, x)) \
X(a, f32_vexp, exp, f32-vexp, (int n, const float* x, float* y), (n, x, y)) \
X(a, f32_softmax, softmax, f32-softmax, (int n, float* x), (n, x)) \
X(a, f32_attention, attention, f32-attention, (int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, const float* k, int ldk, const float* v, int ldv, const std::uint8_t* key_mask, float* o, int ldo, int h0, int h1, float* scratch), (lq, lk, heads, dh, scale, q, ldq, k, ldk, v, ldv, key_mask, o, ldo, h0, h1, scratch))
