// Helpers of the kernel tests: guarded buffers, sentinels, the per-ISA loop,
// mismatch bookkeeping.
#pragma once

#include <doctest/doctest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "kernels/kernels.h"
#include "kernels/reference.h"

namespace dfp::kernels::test {

// One float ulp at 1 (FLT_EPSILON = 2^-23): the unit of every tolerance.
inline constexpr double kEps = 1.0 / (1 << 23);

// n elements whose end touches a PROT_NONE page, so a read or write past the
// end faults at once. The start is aligned only as far as n allows (the
// kernels must not assume more); n a multiple of 16 floats gives 64 bytes.
template <class T = float>
class Guarded {
 public:
  explicit Guarded(std::size_t n) : n_(n) {
    const std::size_t page = std::size_t(sysconf(_SC_PAGESIZE));
    const std::size_t bytes = (n * sizeof(T) + page - 1) / page * page;
    map_bytes_ = bytes + page;
    void* p = mmap(nullptr, map_bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    REQUIRE(p != MAP_FAILED);
    base_ = static_cast<char*>(p);
    REQUIRE(mprotect(base_ + bytes, page, PROT_NONE) == 0);
    data_ = reinterpret_cast<T*>(base_ + bytes - n * sizeof(T));
  }
  Guarded(const Guarded&) = delete;
  Guarded& operator=(const Guarded&) = delete;
  Guarded(Guarded&& o) noexcept
      : n_(std::exchange(o.n_, 0)), map_bytes_(std::exchange(o.map_bytes_, 0)),
        base_(std::exchange(o.base_, nullptr)), data_(std::exchange(o.data_, nullptr)) {}
  ~Guarded() {
    if (base_) munmap(base_, map_bytes_);
  }
  T* data() { return data_; }
  const T* data() const { return data_; }
  std::size_t size() const { return n_; }
  T& operator[](std::size_t i) { return data_[i]; }
  const T& operator[](std::size_t i) const { return data_[i]; }

 private:
  std::size_t n_ = 0, map_bytes_ = 0;
  char* base_ = nullptr;
  T* data_ = nullptr;
};

// A quiet NaN with a payload: what every element a kernel must not touch
// holds. Compared bitwise; read by mistake into a result it shows as NaN.
inline float sentinel() {
  const std::uint32_t bits = 0x7fc5a5a5u;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}
inline std::uint32_t bits_of(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, 4);
  return b;
}

// An output buffer: n elements plus kGuard sentinels after them, the whole in
// a Guarded mapping. snapshot() records the contents before the kernel runs;
// changed_outside(written) counts elements that changed although
// written(i) is false (the guard is never written).
class Out {
 public:
  static constexpr std::size_t kGuard = 67;
  explicit Out(std::size_t n) : n_(n), buf_(n + kGuard) {
    for (std::size_t i = 0; i < n + kGuard; ++i) buf_[i] = sentinel();
  }
  float* data() { return buf_.data(); }
  float& operator[](std::size_t i) { return buf_[i]; }
  std::size_t size() const { return n_; }
  void snapshot() { before_.assign(buf_.data(), buf_.data() + n_ + kGuard); }
  const std::vector<float>& before() const { return before_; }
  template <class F>
  std::size_t changed_outside(F written) const {
    std::size_t bad = 0;
    for (std::size_t i = 0; i < n_ + kGuard; ++i) {
      const bool may = i < n_ && written(i);
      if (!may && bits_of(buf_[i]) != bits_of(before_[i])) ++bad;
    }
    return bad;
  }
  std::vector<float> copy() const { return std::vector<float>(buf_.data(), buf_.data() + n_); }

 private:
  std::size_t n_;
  Guarded<float> buf_;
  std::vector<float> before_;
};

struct Rng {
  std::mt19937 gen;
  explicit Rng(unsigned seed) : gen(seed) {}
  float uniform(float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(gen); }
  int below(int n) { return int(gen() % unsigned(n)); }
  template <class Buf>
  void fill(Buf& b, std::size_t n, float lo, float hi) {
    for (std::size_t i = 0; i < n; ++i) b[i] = uniform(lo, hi);
  }
};

// Collects mismatches so a sweep of thousands of values makes one assertion.
struct Mismatches {
  std::size_t count = 0;
  std::size_t checked = 0;
  std::string first;
  double worst = 0.0;  // largest |got - want| / tol seen
  // NaN always fails; infinities must match exactly.
  bool check(float got, double want, double tol, const std::string& where) {
    ++checked;
    bool ok;
    double ratio = 0.0;
    if (std::isnan(got)) {
      ok = false;
    } else if (std::isinf(want) || std::isinf(got)) {
      ok = double(got) == want;
    } else {
      const double err = std::fabs(double(got) - want);
      ratio = tol > 0 ? err / tol : (err > 0 ? INFINITY : 0.0);
      ok = err <= tol;
    }
    if (ratio > worst && !std::isinf(ratio)) worst = ratio;
    if (!ok) {
      if (count == 0) {
        std::ostringstream s;
        s.precision(9);
        s << where << ": got " << got << ", want " << want << ", tol " << tol;
        first = s.str();
      }
      ++count;
    }
    return ok;
  }
};

#define DFP_CHECK_MISMATCHES(mm) \
  CHECK_MESSAGE((mm).count == 0, (mm).count << " of " << (mm).checked << " wrong; first: " << (mm).first)

inline bool& forced_by_tests() {
  static bool forced = false;
  return forced;
}

// The highest path to test: DFP_ISA caps it (DFP_ISA=avx2 keeps AVX-512 code
// out of a valgrind run), else every path.
inline int isa_cap() {
  Isa cap;
  if (parse_isa(std::getenv("DFP_ISA"), &cap)) return int(cap);
  return kIsaCount - 1;
}

// Runs body(isa) on every path this machine supports, forced, and checks that
// the calls it made all went to that path (MLAS-style reachability check: no
// test passes on a silent fallback to another path).
template <class F>
void for_each_isa(F&& body) {
  for (int i = 0; i < kIsaCount; ++i) {
    const Isa isa = Isa(i);
    if (!isa_supported(isa) || i > isa_cap()) {
      MESSAGE("path ", std::string(isa_name(isa)), " not tested: ", std::string(isa_supported(isa) ? "above DFP_ISA" : "not supported here"));
      continue;
    }
    force_isa(isa);
    forced_by_tests() = true;
    REQUIRE(active_isa() == isa);
    std::uint64_t before[kIsaCount];
    for (int j = 0; j < kIsaCount; ++j) before[j] = isa_calls(Isa(j));
    INFO("ISA path ", std::string(isa_name(isa)));
    body(isa);
    CHECK_MESSAGE(isa_calls(isa) > before[i], "no kernel call reached path ", std::string(isa_name(isa)));
    for (int j = 0; j < kIsaCount; ++j) {
      if (j != i) CHECK_MESSAGE(isa_calls(Isa(j)) == before[j], "a call went to path ", std::string(isa_name(Isa(j))));
    }
  }
}

inline const char* act_name(Act a) {
  switch (a) {
    case Act::none: return "none";
    case Act::gelu_erf: return "gelu_erf";
    case Act::gelu_tanh: return "gelu_tanh";
    case Act::silu: return "silu";
  }
  return "?";
}

inline constexpr Act kActs[] = {Act::none, Act::gelu_erf, Act::gelu_tanh, Act::silu};

// Bound on the error of the vector/libm activations at argument v with
// result a: xsimd's erf, tanh, exp (Cephes-derived) and glibc's are within a
// few ulp of their own result; the formula around them (x/sqrt2, 1 + f,
// 0.5 x * ..., x / (1 + e)) adds a few roundings, each eps * |operand|.
// The 1 + erf and 1 + tanh forms lose the relative accuracy of a (not the
// absolute one, eps * |v|) where they cancel for v << 0, as in PyTorch.
inline double act_tol(Act act, double v, double a) {
  if (act == Act::none) return 0.0;
  return 8 * kEps * (std::fabs(v) + std::fabs(a)) + 1e-36;
}

// Largest |act'(v)| over all v: how far an error in the argument can grow.
inline double act_lipschitz(Act act) { return act == Act::none ? 1.0 : 1.13; }

}  // namespace dfp::kernels::test
