// Run-time dispatch of the kernels (baseline code, no ISA flags).
//
// As in ONNX Runtime's MLAS platform.cpp: the table starts with the portable
// `scalar` path, then each path of kernels/isa.inc this target compiles is
// switched on only after the CPU check of its family says it can run:
//   x86      cpuid says the CPU has the instructions and xgetbv says the OS
//            saves the registers (YMM state for AVX2, opmask + ZMM state for
//            AVX-512);
//   aarch64  the kernel reports Advanced SIMD (HWCAP_ASIMD: NEON with vector
//            FMA, part of every Armv8-A CPU); without it the scalar path serves.
// The active path is best_isa(), or DFP_ISA at first use, or whatever
// force_isa() set.
#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "kernels/bf16.h"
#include "kernels/f16.h"
#include "kernels/kernel-table.h"

#if DFP_ISA_X86
#include <cpuid.h>
#elif DFP_ISA_AARCH64
#include <asm/hwcap.h>
#include <sys/auxv.h>
#endif

namespace dfp::kernels {
namespace {

constexpr const char* kIsaNames[kIsaCount] = {
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) name,
#include "kernels/isa.inc"
#undef DFP_ISA_PATH
};

#if DFP_ISA_X86
std::uint64_t xgetbv0() {
  std::uint32_t lo = 0, hi = 0;
  __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
  return lo | (std::uint64_t(hi) << 32);
}

// Bit i = Isa i the CPU and OS can run.
std::uint32_t cpu_isa_mask() {
  std::uint32_t mask = 1u << int(Isa::scalar);
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (!__get_cpuid(1, &a, &b, &c, &d)) return mask;
  const bool ssse3 = c & (1u << 9), fma = c & (1u << 12), sse41 = c & (1u << 19), sse42 = c & (1u << 20);
  const bool osxsave = c & (1u << 27), avx = c & (1u << 28);
  if (!(ssse3 && sse41 && sse42)) return mask;
  mask |= 1u << int(Isa::sse42);
  if (!(osxsave && avx && fma)) return mask;
  const std::uint64_t xcr0 = xgetbv0();
  const bool os_ymm = (xcr0 & 0x6) == 0x6;            // XMM | YMM state
  const bool os_zmm = (xcr0 & 0xe6) == 0xe6;          // + opmask, ZMM_Hi256, Hi16_ZMM
  if (__get_cpuid_max(0, nullptr) < 7) return mask;
  __cpuid_count(7, 0, a, b, c, d);
  const bool avx2 = b & (1u << 5);
  const bool avx512f = b & (1u << 16), avx512dq = b & (1u << 17), avx512bw = b & (1u << 30),
             avx512vl = b & (1u << 31);
  if (!(avx2 && os_ymm)) return mask;
  mask |= 1u << int(Isa::avx2);
  if (avx512f && avx512dq && avx512bw && avx512vl && os_zmm) mask |= 1u << int(Isa::avx512);
  return mask;
}
#elif DFP_ISA_AARCH64
std::uint32_t cpu_isa_mask() {
  std::uint32_t mask = 1u << int(Isa::scalar);
  if (getauxval(AT_HWCAP) & HWCAP_ASIMD) mask |= 1u << int(Isa::neon);
  return mask;
}
#else
std::uint32_t cpu_isa_mask() { return 1u << int(Isa::scalar); }
#endif

struct Platform {
  const KernelTable* table[kIsaCount] = {};
  std::uint32_t mask = 0;
  Isa best = Isa::scalar;

  Platform() {
    // Every path compiled here, switched on where the CPU runs it (scalar
    // always: cpu_isa_mask() sets its bit).
    const std::uint32_t cpu = cpu_isa_mask();
#define DFP_ISA_PATH(id, name, family, arch, flags, ...)                            \
  DFP_ISA_BUILT_##family(static const KernelTable id = DFP_KERNEL_TABLE(id); \
                         if (cpu & (1u << int(Isa::id))) table[int(Isa::id)] = &id;)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH
    for (int i = 0; i < kIsaCount; ++i) {
      if (table[i]) {
        mask |= 1u << i;
        best = Isa(i);
      }
    }
  }
};

const Platform& platform() {
  static const Platform p;
  return p;
}

// -1 until the first use resolves DFP_ISA.
std::atomic<int> g_active{-1};

// The per-path call counts (isa_calls), kept per thread so that no two
// threads of a plan write the same cache line on every kernel call: each
// thread takes a slot of its own at its first call (threads past kSlots share
// the last one, still correct), and a read sums the slots. Relaxed counts: a
// read is exact once the counting threads have synchronised with the reader
// (a team job's end does that). A slot of one thread is bumped with a plain
// load and store (no locked instruction); the shared last slot with fetch_add.
constexpr int kSlots = 64;
struct alignas(64) Slot {
  std::atomic<std::uint64_t> n[kIsaCount];
  std::atomic<std::uint64_t> macs;  // kernel_macs()
  std::atomic<std::uint64_t> bf16[3];  // bf16_calls()
  std::atomic<std::uint64_t> f16[2];   // f16_calls()
};
Slot g_calls[kSlots];
std::atomic<int> g_slots{0};

Slot& my_slot() {
  thread_local Slot* slot = nullptr;
  if (!slot) {
    const int i = g_slots.fetch_add(1, std::memory_order_relaxed);
    slot = &g_calls[i < kSlots ? i : kSlots - 1];
  }
  return *slot;
}

std::string names_in(std::uint32_t mask) {
  std::string s;
  for (int i = 0; i < kIsaCount; ++i) {
    if (!(mask & (1u << i))) continue;
    if (!s.empty()) s += ", ";
    s += kIsaNames[i];
  }
  return s.empty() ? "none" : s;
}

bool valid(Isa isa) { return int(isa) >= 0 && int(isa) < kIsaCount; }

// Adds `by` to counter `n` of slot `s` (the calling thread's): a plain load
// and store on a thread's own slot, fetch_add on the shared last one.
void add(const Slot& s, std::atomic<std::uint64_t>& n, std::uint64_t by) {
  if (&s != &g_calls[kSlots - 1])
    n.store(n.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
  else
    n.fetch_add(by, std::memory_order_relaxed);
}

// The table of the active path; counts the call.
const KernelTable& use() {
  int v = g_active.load(std::memory_order_relaxed);
  if (v < 0) v = int(active_isa());
  Slot& s = my_slot();
  add(s, s.n[v], 1);
  return *platform().table[v];
}

// The multiply-adds of a dispatched call (kernel_macs): gemm's and
// attention's; the other kernels' overloads match the variadic fallback.
std::uint64_t macs(int m, const float*, int, const PackedLinear& w, const Epilogue&, float*, int, int n0, int n1) {
  return m > 0 && n1 > n0 ? std::uint64_t(m) * std::uint64_t(w.k) * std::uint64_t(n1 - n0) : 0;
}
std::uint64_t macs(int lq, int lk, int, int dh, float, const float*, int, const float*, int, const float*, int,
                   const std::uint8_t*, float*, int, int h0, int h1, float*) {
  return lq > 0 && lk > 0 && h1 > h0 ? 2 * std::uint64_t(lq) * std::uint64_t(lk) * std::uint64_t(dh) * std::uint64_t(h1 - h0)
                                     : 0;
}
template <class... A>
std::uint64_t macs(const A&...) {
  return 0;
}

void add_macs(std::uint64_t n) {
  if (!n) return;
  Slot& s = my_slot();
  add(s, s.macs, n);
}

// A gemm whose rows are rounded to bf16 or fp16 at the input (kernels/bf16.h,
// kernels/f16.h): a native kernel on its panels (avx512bf16 or bfdot on
// k-pair bf16 panels, fmlal on fp16 panels), or the emulated path (the rows
// rounded into a stack tile, the active path's fp32 gemm on the values'
// fp32 panels). Every other call: false, the table serves it.
bool reduced_route(int m, const float* x, int ldx, const PackedLinear& w, const Epilogue& e, float* y, int ldy,
                   int n0, int n1) {
  if (!w.bf16_input && !w.f16_input) return false;
  if (m <= 0 || n0 >= n1) return true;
  Slot& s = my_slot();
  if (w.bf16_input && w.wt_bf16) {
#if DFP_ISA_X86
    add(s, s.bf16[int(Bf16Path::avx512bf16)], 1);
    bf16_gemm__avx512bf16(m, x, ldx, w, e, y, ldy, n0, n1);
    return true;
#elif DFP_ISA_AARCH64
    add(s, s.bf16[int(Bf16Path::bfdot)], 1);
    bf16_gemm__bfdot(m, x, ldx, w, e, y, ldy, n0, n1);
    return true;
#else
    throw std::logic_error("gemm: k-pair bf16 panels on a build without a bf16 kernel");
#endif
  }
  if (w.f16_input && w.wt_f16) {
#if DFP_ISA_AARCH64
    add(s, s.f16[int(F16Path::fmlal)], 1);
    f16_gemm__fmlal(m, x, ldx, w, e, y, ldy, n0, n1);
    return true;
#else
    throw std::logic_error("gemm: fp16 panels on a build without the fmlal kernel");
#endif
  }
  if (w.bf16_input)
    add(s, s.bf16[int(Bf16Path::emulated)], 1);
  else
    add(s, s.f16[int(F16Path::emulated)], 1);
  float (*const round)(float) = w.bf16_input ? bf16_round : f16_round;
  const int k = w.k;
  if (k > kLinearTileFloats)
    throw std::invalid_argument(std::string("gemm: ") + (w.bf16_input ? "bf16" : "fp16") + " inputs of " +
                                std::to_string(k) + " columns, expected at most " + std::to_string(kLinearTileFloats));
  PackedLinear wf = w;
  wf.bf16_input = wf.f16_input = false;
  const KernelTable& t = use();
  const int rb = kLinearTileFloats / k;
  alignas(64) float tile[kLinearTileFloats];
  for (int r0 = 0; r0 < m; r0 += rb) {
    const int r1 = std::min(m, r0 + rb);
    for (int r = r0; r < r1; ++r)
      for (int c = 0; c < k; ++c) tile[std::size_t(r - r0) * k + c] = round(x[std::size_t(r) * ldx + c]);
    Epilogue er = e;
    if (er.gate) er.gate += std::size_t(r0) * er.ldg;
    if (er.row_bias) er.row_bias += r0;
    t.gemm(r1 - r0, tile, k, wf, er, y + std::size_t(r0) * ldy, ldy, n0, n1);
  }
  return true;
}
template <class... A>
bool reduced_route(const A&...) {
  return false;
}

// A path forced by an environment variable at first use (DFP_BF16,
// DFP_FP16: "emulate"), or by force_*_path(): -2 not read yet, -1 automatic,
// else the forced path's number.
struct Forced {
  const char* env;
  const char* what;  // the models it is for
  std::atomic<int> v{-2};
};
Forced g_bf16_forced{"DFP_BF16", "bf16"};
Forced g_f16_forced{"DFP_FP16", "fp16"};

int forced(Forced& f) {
  int v = f.v.load(std::memory_order_acquire);
  if (v != -2) return v;
  const char* env = std::getenv(f.env);
  int chosen = -1;
  if (env && *env) {
    if (std::string(env) != "emulate")
      throw std::runtime_error(std::string(f.env) + "=\"" + env + "\": expected \"emulate\" (run " + f.what +
                               " models on the emulated fallback) or unset");
    chosen = 0;  // Bf16Path::emulated, F16Path::emulated
  }
  int expected = -2;
  f.v.compare_exchange_strong(expected, chosen, std::memory_order_acq_rel);
  return f.v.load(std::memory_order_acquire);
}
void set_forced(Forced& f, int v) {
  forced(f);  // the variable read (and checked) first, so it cannot override this later
  f.v.store(v, std::memory_order_release);
}

bool cpu_bf16() {
#if DFP_ISA_X86
  if (!(platform().mask & (1u << int(Isa::avx512)))) return false;
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (__get_cpuid_max(0, nullptr) < 7) return false;
  __cpuid_count(7, 1, a, b, c, d);
  return a & (1u << 5);  // AVX512_BF16
#else
  return false;
#endif
}

// aarch64: the kernel's report (HWCAP2_BF16: BFDOT, BFMMLA, BFCVT;
// HWCAP_ASIMDFHM: FMLAL/FMLAL2), beside Advanced SIMD.
bool cpu_arm(int which) {
#if DFP_ISA_AARCH64
  if (!(platform().mask & (1u << int(Isa::neon)))) return false;
  return which == 0 ? (getauxval(AT_HWCAP2) & HWCAP2_BF16) != 0 : (getauxval(AT_HWCAP) & HWCAP_ASIMDFHM) != 0;
#else
  (void)which;
  return false;
#endif
}

}  // namespace

const char* bf16_path_name(Bf16Path p) {
  return p == Bf16Path::avx512bf16 ? "avx512bf16" : p == Bf16Path::bfdot ? "bfdot" : "emulated";
}
const char* f16_path_name(F16Path p) { return p == F16Path::fmlal ? "fmlal" : "emulated"; }

bool cpu_has_avx512bf16() {
  static const bool has = cpu_bf16();
  return has;
}
bool cpu_has_arm_bf16() {
  static const bool has = cpu_arm(0);
  return has;
}
bool cpu_has_fhm() {
  static const bool has = cpu_arm(1);
  return has;
}

Bf16Path bf16_path() {
  const int f = forced(g_bf16_forced);
  if (f >= 0) return Bf16Path(f);
  if (cpu_has_avx512bf16() && active_isa() == Isa::avx512) return Bf16Path::avx512bf16;
#if DFP_ISA_AARCH64
  if (cpu_has_arm_bf16() && active_isa() == Isa::neon) return Bf16Path::bfdot;
#endif
  return Bf16Path::emulated;
}

void force_bf16_path(Bf16Path p) {
  if (p == Bf16Path::avx512bf16 && !cpu_has_avx512bf16())
    throw std::invalid_argument("force_bf16_path(avx512bf16): this CPU has no AVX512-BF16");
  if (p == Bf16Path::bfdot && !cpu_has_arm_bf16())
    throw std::invalid_argument("force_bf16_path(bfdot): this CPU has no FEAT_BF16 (BFDOT)");
  set_forced(g_bf16_forced, int(p));
}

void clear_forced_bf16_path() { set_forced(g_bf16_forced, -1); }

std::uint64_t bf16_calls(Bf16Path p) {
  std::uint64_t n = 0;
  for (const Slot& s : g_calls) n += s.bf16[unsigned(p) % 3].load(std::memory_order_relaxed);
  return n;
}

F16Path f16_path() {
  const int f = forced(g_f16_forced);
  if (f >= 0) return F16Path(f);
#if DFP_ISA_AARCH64
  if (cpu_has_fhm() && active_isa() == Isa::neon) return F16Path::fmlal;
#endif
  return F16Path::emulated;
}

void force_f16_path(F16Path p) {
  if (p == F16Path::fmlal && !cpu_has_fhm())
    throw std::invalid_argument("force_f16_path(fmlal): this CPU has no FEAT_FHM (FMLAL)");
  set_forced(g_f16_forced, int(p));
}

void clear_forced_f16_path() { set_forced(g_f16_forced, -1); }

std::uint64_t f16_calls(F16Path p) {
  std::uint64_t n = 0;
  for (const Slot& s : g_calls) n += s.f16[unsigned(p) % 2].load(std::memory_order_relaxed);
  return n;
}


const char* isa_name(Isa isa) { return valid(isa) ? kIsaNames[int(isa)] : "unknown"; }

bool parse_isa(const char* name, Isa* out) {
  if (!name) return false;
  for (int i = 0; i < kIsaCount; ++i) {
    if (std::string(name) == kIsaNames[i]) {
      if (out) *out = Isa(i);
      return true;
    }
  }
  return false;
}

std::uint32_t supported_isa_mask() { return platform().mask; }

bool isa_supported(Isa isa) { return valid(isa) && (platform().mask & (1u << int(isa))); }

Isa best_isa() { return platform().best; }

Isa isa_from_env(const char* value, std::uint32_t supported) {
  if (!value || !*value) {
    Isa best = Isa::scalar;
    for (int i = 0; i < kIsaCount; ++i) {
      if (supported & (1u << i)) best = Isa(i);
    }
    return best;
  }
  Isa isa;
  if (!parse_isa(value, &isa)) {
    throw std::runtime_error("DFP_ISA=\"" + std::string(value) + "\" names no ISA path (known: " +
                             names_in((1u << kIsaCount) - 1) + "; supported here: " + names_in(supported) + ")");
  }
  if (!(supported & (1u << int(isa)))) {
    throw std::runtime_error("DFP_ISA=\"" + std::string(value) + "\": the " + kIsaNames[int(isa)] +
                             " path is not supported here (supported here: " + names_in(supported) + ")");
  }
  return isa;
}

Isa isa_from_env(const char* value) { return isa_from_env(value, supported_isa_mask()); }

Isa active_isa() {
  int v = g_active.load(std::memory_order_acquire);
  if (v >= 0) return Isa(v);
  const Isa chosen = isa_from_env(std::getenv("DFP_ISA"));
  int expected = -1;
  g_active.compare_exchange_strong(expected, int(chosen), std::memory_order_acq_rel);  // force_isa may have won
  return Isa(g_active.load(std::memory_order_acquire));
}

void force_isa(Isa isa) {
  if (!valid(isa)) {
    throw std::invalid_argument("force_isa(Isa(" + std::to_string(int(isa)) +
                                ")): no such ISA path (supported here: " + names_in(supported_isa_mask()) + ")");
  }
  if (!isa_supported(isa)) {
    throw std::invalid_argument(std::string("force_isa(") + kIsaNames[int(isa)] + "): the " + kIsaNames[int(isa)] +
                                " path is not supported here (supported here: " +
                                names_in(supported_isa_mask()) + ")");
  }
  g_active.store(int(isa), std::memory_order_release);
}

std::uint64_t isa_calls(Isa isa) {
  if (!valid(isa)) return 0;
  std::uint64_t n = 0;
  for (const Slot& s : g_calls) n += s.n[int(isa)].load(std::memory_order_relaxed);
  return n;
}

std::uint64_t kernel_macs() {
  std::uint64_t n = 0;
  for (const Slot& s : g_calls) n += s.macs.load(std::memory_order_relaxed);
  return n;
}

// The kernels: count the call (and its multiply-adds), run the active path.

#define DFP_KERNEL_DISPATCH(a, op, name, unit, params, args) \
  void name params {                                        \
    add_macs(macs args);                                    \
    if (reduced_route args) return;                            \
    use().name args;                                        \
  }
DFP_KERNELS(DFP_KERNEL_DISPATCH, _)
#undef DFP_KERNEL_DISPATCH

void transpose(int rows, int cols, const float* x, int ldx, float* y, int ldy) {
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) y[std::size_t(c) * ldy + r] = x[std::size_t(r) * ldx + c];
}

// Composed of the dispatched kernels above (each counts its own call).
void linear(const LinearArgs& a) {
  if (a.m <= 0 || a.n0 >= a.n1) return;
  if (!a.norm) {
    for (int r = 0; r < a.ranges; ++r)
      gemm(a.m, a.x, a.ldx, a.w, a.e, a.y, a.ldy, a.n0 + r * a.range_stride, a.n1 + r * a.range_stride);
    return;
  }
  const RowNorm& nm = *a.norm;
  const int k = a.w.k;
  if (k > kLinearTileFloats)
    throw std::invalid_argument("linear: a LayerNorm'd A side of " + std::to_string(k) + " columns, expected at most " +
                                std::to_string(kLinearTileFloats));
  // Up to 12 rows (the widest register tile), within the tile.
  const int rb = std::max(1, std::min(12, kLinearTileFloats / k));
  alignas(64) float tile[kLinearTileFloats];
  for (int r0 = 0; r0 < a.m; r0 += rb) {
    const int r1 = std::min(a.m, r0 + rb);
    if (!nm.table) {
      layernorm(r1 - r0, k, a.x + std::size_t(r0) * a.ldx, a.ldx, nm.gamma, nm.beta, 1e-5f, nullptr, nullptr, 0, tile, k);
    } else {
      // Rows sharing a table row share one call with the row broadcast.
      for (int i = r0; i < r1;) {
        int j = i + 1;
        while (j < r1 && nm.rowt[j] == nm.rowt[i]) ++j;
        const float* row = nm.table + std::size_t(nm.rowt[i]) * nm.table_ld + nm.shift;
        if (nm.table_affine)
          layernorm(j - i, k, a.x + std::size_t(i) * a.ldx, a.ldx, row, row + k, 1e-5f, nullptr, nullptr, 0,
                    tile + std::size_t(i - r0) * k, k);
        else
          layernorm(j - i, k, a.x + std::size_t(i) * a.ldx, a.ldx, nm.gamma, nm.beta, 1e-5f, row, row + k, 0,
                    tile + std::size_t(i - r0) * k, k);
        i = j;
      }
    }
    Epilogue e = a.e;
    if (e.gate) e.gate += std::size_t(r0) * e.ldg;
    if (e.row_bias) e.row_bias += r0;
    for (int r = 0; r < a.ranges; ++r)
      gemm(r1 - r0, tile, k, a.w, e, a.y + std::size_t(r0) * a.ldy, a.ldy, a.n0 + r * a.range_stride,
           a.n1 + r * a.range_stride);
  }
}


void attention_kt(int lq, int lk, int dh, float scale, const float* q, int ldq, const float* kt, int ldkt,
                  const float* v, int ldv, float* o, int ldo, int h0, int h1, float* scratch) {
  for (int h = h0; h < h1; ++h) {
    const PackedLinear keys{kt + std::size_t(h) * dh * ldkt, nullptr, dh, lk, ldkt};
    gemm(lq, q + std::size_t(h) * dh, ldq, keys, Epilogue{}, scratch, ldkt, 0, lk);
    for (int i = 0; i < lq; ++i) {
      float* s = scratch + std::size_t(i) * ldkt;
      for (int j = 0; j < lk; ++j) s[j] *= scale;
      softmax(lk, s);
    }
    const PackedLinear values{v + std::size_t(h) * dh, nullptr, lk, dh, ldv};
    gemm(lq, scratch, ldkt, values, Epilogue{}, o + std::size_t(h) * dh, ldo, 0, dh);
  }
}

}  // namespace dfp::kernels
