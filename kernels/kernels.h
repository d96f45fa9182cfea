// SIMD primitives of the runtime, dispatched at run time to the best ISA the
// CPU has. Every kernel has a scalar reference with fp64 accumulation in
// kernels/reference.h; the tests hold each ISA path against it.
//
// Conventions
// * Row-major float32 everywhere; `ld*` are row strides in floats.
// * A Linear layer y = x W^T + b (PyTorch weight W [N][K], out x in) is packed
//   once at load time into W^T in panels of 16 columns, [ceil(N/16)][K][16]:
//   each panel's K rows of 64 bytes are contiguous, so a column block streams
//   through memory in order (what the hardware prefetchers follow best), and
//   the padding columns are zero, so any ISA loads full vectors along N.
// * Work is split by the caller: gemm computes output columns [n0, n1),
//   row kernels take the rows they are given. Every reduction (over K in gemm,
//   over a row in layernorm/softmax) runs in one fixed order that does not
//   depend on n0/n1 or on how rows are split, so one and two threads give the
//   same bits.
#pragma once

#include <cstddef>
#include <cstdint>

namespace dfp::kernels {

// Instruction-set paths, in increasing order of preference, as kernels/isa.inc
// lists them (Isa i is its i-th entry). `scalar` is the portable path (plain
// C++, float accumulation), always present.
enum class Isa : int {
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) id,
#include "kernels/isa.inc"
#undef DFP_ISA_PATH
};
inline constexpr int kIsaCount = 0
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) +1
#include "kernels/isa.inc"
#undef DFP_ISA_PATH
    ;

const char* isa_name(Isa isa);          // its name in kernels/isa.inc: "scalar", "sse4.2", ..., "neon"
bool parse_isa(const char* name, Isa* out);
bool isa_supported(Isa isa);            // compiled in and the CPU (and OS) supports it
Isa best_isa();                         // the best supported path
// The path dispatch uses now. At first use it is best_isa(), or the one named
// by the environment variable DFP_ISA (an unsupported or unknown name there is
// a std::runtime_error naming the value and the supported ones).
Isa active_isa();
// Forces a path (tests, benchmarks, valgrind). Throws std::invalid_argument
// naming the ISA when it is not supported here.
void force_isa(Isa isa);
// How many kernel calls each path has served since start-up: lets a test prove
// that the path it meant to test really ran.
std::uint64_t isa_calls(Isa isa);
// The multiply-adds the dispatched gemm and attention calls were asked for
// since start-up (gemm: m x k x (n1 - n0); attention: 2 x lq x lk x dh per
// head), summed over every path and thread: lets a test tie a FLOP count to
// the work the kernels ran. The generated sets' fused kernels do not pass
// through dispatch and are not counted (plan on the generic path to count).
std::uint64_t kernel_macs();
// The paths isa_supported() accepts, as a set: bit i is Isa i.
std::uint32_t supported_isa_mask();
// What active_isa() makes of a DFP_ISA value at first use: best_isa() for
// nullptr or "", else the named path; an unknown or unsupported name throws
// the std::runtime_error active_isa() throws. The two-argument form takes the
// set of supported paths (bit i = Isa i), so a test can reach the unsupported
// branch on any machine.
Isa isa_from_env(const char* value);
Isa isa_from_env(const char* value, std::uint32_t supported);

enum class Act : int { none = 0, gelu_erf = 1, gelu_tanh = 2, silu = 3 };

inline constexpr int kPackAlign = 16;  // panel width; packed_ld(n) is a multiple of this
inline int packed_ld(int n) { return (n + kPackAlign - 1) / kPackAlign * kPackAlign; }
inline std::size_t packed_size(int n, int k) { return std::size_t(packed_ld(n)) * std::size_t(k); }
// W [N][K] -> W^T in panels [packed_ld(N) / 16][K][16], zero padded. `out`
// holds packed_size(N, K) floats.
void pack_linear(const float* w, int n, int k, float* out);

// The right operand of a GEMM, W^T [K][N]: element (k, c) is at
// wt[(c / 16) * pstride + k * ldw + c % 16]. pack_linear's panels are
// ldw = 16, pstride = 16 K (panels()); a row-major [K][ldw] matrix
// (activations as the right operand) is pstride = 16, the default.
struct PackedLinear {
  const float* wt = nullptr;    // 64-byte aligned
  const float* bias = nullptr;  // [N] or nullptr
  int k = 0;
  int n = 0;
  int ldw = 0;                  // floats from row k to row k + 1
  int pstride = kPackAlign;     // floats from a 16-column panel to the next
  // bf16 GEMM inputs (kernels/bf16.h): the rows of x are rounded to bf16 at
  // the GEMM input; wt_bf16, when set, is pack_linear_bf16's k-pair panels
  // (wt unused), else wt holds the bf16 values as fp32 panels (emulated).
  const std::uint16_t* wt_bf16 = nullptr;
  bool bf16_input = false;
  // fp16 GEMM inputs (kernels/f16.h), the same way: wt_f16, when set, is
  // pack_linear_f16's fp16 panels (wt unused), else wt holds the fp16
  // values as fp32 panels (emulated).
  const std::uint16_t* wt_f16 = nullptr;
  bool f16_input = false;
};
// pack_linear's layout of W^T [K][N].
inline PackedLinear panels(const float* wt, const float* bias, int k, int n) {
  return {wt, bias, k, n, kPackAlign, kPackAlign * k};
}

// What the GEMM does with v = sum_k x[m,k] w[n,k] (+ bias[n]) (+ row_bias[m])
// before storing:
//   v = act(v);  y = accumulate ? y + (gate ? gate[m*ldg+n] : 1) * v : v
// row_bias is the bias of a token MLP computed as W . Z (weights on the left):
// one value per output row.
struct Epilogue {
  Act act = Act::none;
  const float* row_bias = nullptr;
  const float* gate = nullptr;
  int ldg = 0;
  bool accumulate = false;
};

// Y[m, n] for m in [0, M), n in [n0, n1). The sum over k runs k = 0..K-1 in
// order (one fma per k), then bias, row bias, act, gate/residual.
// w may be pack_linear's panels or any row-major [K][ldw] matrix with
// ldw >= n (say, activations as the right operand): no column past n is read
// then, and the right-edge vector costs a masked load per k.
void gemm(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
          int n0, int n1);

// A fused linear layer, y[r, n0:n1] = epilogue(A[r, :] . W^T[:, n0:n1]) for
// rows r < m, with the A side either the rows of x as they are or each row
// LayerNorm'd on the way in (eps 1e-5; `norm`), then adaLN-modulated,
// a * (1 + scale) + shift, with the (shift, scale) of the row's table row.
// The rows are normalised into an L1 tile the GEMM reads: no normalised copy
// of x goes through memory, and each value has the bits of layernorm()
// followed by gemm() on the same rows.
// How a fused linear forms its A side and stores its result (the fixed-shape
// kernels take them as constants; linear() reads them from the arguments).
enum class ASide : int { rows, layernorm };
enum class Store : int { store, accumulate, gated };

struct RowNorm {
  const float* gamma = nullptr;  // [K] or nullptr (1)
  const float* beta = nullptr;   // [K] or nullptr (0)
  // Modulation: row r uses table[rowt[r] * table_ld + shift + c] as the shift
  // and table[... + shift + K + c] as the scale of column c; none when null.
  const float* table = nullptr;
  int table_ld = 0;
  int shift = 0;
  const int* rowt = nullptr;     // indexed from row 0 of x
  // With a table: its row holds gamma at `shift` and beta at `shift + K`
  // instead, the LayerNorm's own gamma/beta are not used, and a row is
  // LN(x) * gamma + beta with no "1 +" (Flow Planner's adaptive LayerNorm,
  // FLOW_PLANNER.md 4.3; the bits of layernorm() with that gamma and beta).
  bool table_affine = false;
};
struct LinearArgs {
  int m = 0;
  const float* x = nullptr;
  int ldx = 0;
  const RowNorm* norm = nullptr;  // nullptr: the rows as they are
  PackedLinear w;
  Epilogue e;                     // gate and row_bias indexed from row 0
  float* y = nullptr;
  int ldy = 0;
  // Columns [n0 + r * range_stride, n1 + r * range_stride) for r < ranges,
  // from one A side (say, one head group's Q, K and V columns of a fused
  // in_proj: ranges 3, range_stride D).
  int n0 = 0, n1 = 0;
  int ranges = 1, range_stride = 0;
};
// The run-time-sized path: layernorm() of up to 12 rows into a stack tile,
// then gemm(), per block of rows. With `norm`, w.k <= kLinearTileFloats
// (std::invalid_argument otherwise).
inline constexpr int kLinearTileFloats = 16384;
void linear(const LinearArgs& a);

// y = (x - mean) / sqrt(var + eps) * gamma + beta per row (biased variance),
// then, when shift/scale are given, y = y * (1 + scale[m]) + shift[m] (adaLN).
// gamma/beta may be nullptr (1 and 0). x and y may alias.
void layernorm(int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
               const float* shift, const float* scale, int ldm, float* y, int ldy);

// In place, n contiguous floats.
void activate(Act act, int n, float* x);
// In place, numerically stable (max subtracted). n >= 1.
void softmax(int n, float* x);
void exp(int n, const float* x, float* y);

// Multi-head scaled dot-product attention for heads [h0, h1):
//   O[i, h*dh + d] = sum_j p_ij V[j, h*dh + d],
//   p_i = softmax_j(scale * Q[i, h*dh:] . K[j, h*dh:]) over keys with key_mask[j] == 0.
// key_mask may be nullptr (no mask). A query whose keys are all masked gets O = 0
// (PyTorch would give NaN; the models never produce that case).
// scratch holds at least lk floats.
void attention(int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, const float* k, int ldk,
               const float* v, int ldv, const std::uint8_t* key_mask, float* o, int ldo, int h0, int h1,
               float* scratch);

// The same without a key mask, with the keys given transposed: kt
// [heads * dh][ldkt], key j in column j, ldkt = packed_ld(lk) and columns
// [lk, ldkt) finite (zero). Per head, two GEMMs and a softmax per row:
// S = Q_h K_h^T (the GEMM micro-kernel over dh, lq rows at once), scale,
// softmax, O_h = P V_h. For the decoder's cross-attention, whose keys (the
// encoder's tokens) are fixed for a whole plan, so K^T is made once per
// plan. At lq = 6 / 12, lk = 107, 6 heads of dh = 32 it is 1.36x / 1.59x
// as fast as attention() (which reduces each score across vector lanes) on
// the AVX-512 path and 1.20x / 1.25x on AVX2, 0.9x on SSE4.2
// (`bench_kernels --benchmark_filter=decoder_cross`, one run).
// scratch holds lq * ldkt floats.
void attention_kt(int lq, int lk, int dh, float scale, const float* q, int ldq, const float* kt, int ldkt,
                  const float* v, int ldv, float* o, int ldo, int h0, int h1, float* scratch);
// y[c * ldy + r] = x[r * ldx + c] for r < rows, c < cols (K^T for attention_kt).
void transpose(int rows, int cols, const float* x, int ldx, float* y, int ldy);

}  // namespace dfp::kernels
