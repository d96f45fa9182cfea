// Every fixed-shape kernel of the generated sets, as each set's blocks call
// it (KernelSet::linears: the kernels compiled into the set's own unit, with
// its ISA path's flags), on one ISA path per CTest entry (test_linears_<path>,
// tests/codegen/gen_path.h): against
// the fp64 reference (kernels/reference.h) within the GEMM's tolerance, and
// bit for bit against the run-time-sized kernels::linear on the same path
// (the same fma chain over k from 0 and the same epilogue, so the generated
// and the generic sets agree exactly). Rows known only at run time are tried
// at 1, MR - 1, MR and 2 MR + 3; the head-group column ranges the blocks use;
// rows with their own adaLN table rows; a strided A side; the gate shared by
// every row (ldg 0); table rows that are a LayerNorm's gamma and beta
// (RowNorm::table_affine). Output rows carry sentinels past the last column.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "kernels/bf16.h"
#include "kernels/isa.h"
#include "kernels/kernels.h"
#include "kernels/reference.h"
#include "runtime/blocks/blocks.h"
#include "runtime/core/kernel_registry.h"
#include "tests/codegen/gen_path.h"
#include "tests/kernels/kernel_test_util.h"

using namespace dfp;
using kernels::test::kEps;

namespace {

struct Case {
  int m, ldx, ranges, n0, n1, stride;
  bool modulated, shared_gate;
  bool affine = false;  // the table rows are gamma, beta (RowNorm::table_affine)
};

std::vector<Case> cases_of(const blocks::FixedLinear& g, int lanes) {
  std::vector<int> ms;
  if (g.m) ms = {g.m};
  else ms = {1, std::max(1, g.mr - 1), g.mr, 2 * g.mr + 3};
  std::vector<Case> out;
  for (int m : ms) {
    out.push_back({m, g.k, 1, 0, g.n, 0, false, false});
    if (g.ldb == 0) out.push_back({m, g.k + 3, 1, 0, g.n, 0, g.a == kernels::ASide::layernorm, g.store == kernels::Store::gated});
    if (g.a == kernels::ASide::layernorm) out.push_back({m, g.k, 1, 0, g.n, 0, true, false, true});
    if (g.n >= 3 * lanes) out.push_back({m, g.k, 1, lanes, g.n - lanes, 0, false, false});
    if (g.n % 3 == 0 && (g.n / 3) % lanes == 0 && g.n / 3 >= 2 * lanes)  // a head group of Q, K and V
      out.push_back({m, g.k, 3, lanes, g.n / 3, g.n / 3, g.a == kernels::ASide::layernorm, false});
  }
  return out;
}

constexpr float kSentinel = 4242.0f;

// bf16: the weights as bf16 k-pair panels (an avx512bf16 set's panels kernel),
// the reference ref::linear_bf16; fp32 weights otherwise (also the fallback
// of a bf16 kernel: an fp32 part of a bf16 model).
void check_one(const blocks::FixedLinear& g, const std::string& set, const Case& cs, kernels::test::Rng& rng,
               kernels::test::Mismatches& ref_mm, kernels::test::Mismatches& bits, bool bf16 = false) {
  const int m = cs.m, K = g.k, N = g.n;
  const bool tokens = g.ldb > 0;
  REQUIRE((!bf16 || !tokens));
  // A side: x [m][ldx]; weights W [N][K] (tokens: B [K][ldb] row-major, W^T of it).
  std::vector<float> x(std::size_t(m) * cs.ldx), w(std::size_t(N) * K), bias(static_cast<std::size_t>(N)), row_bias(static_cast<std::size_t>(m));
  rng.fill(x, x.size(), -1, 1);
  rng.fill(w, w.size(), -0.3f, 0.3f);
  rng.fill(bias, bias.size(), -1, 1);
  rng.fill(row_bias, row_bias.size(), -1, 1);
  std::vector<float> packed(tokens ? std::size_t(K) * g.ldb : kernels::packed_size(N, K));
  kernels::PackedLinear pw;
  if (tokens) {
    for (int k = 0; k < K; ++k)
      for (int n = 0; n < N; ++n) packed[std::size_t(k) * g.ldb + n] = w[std::size_t(n) * K + k];
    pw = kernels::PackedLinear{packed.data(), nullptr, K, N, g.ldb};
  } else {
    kernels::pack_linear(w.data(), N, K, packed.data());
    pw = kernels::panels(packed.data(), bias.data(), K, N);
  }
  std::vector<std::uint16_t> w16, packed16;
  if (bf16) {  // pack_linear_bf16's k-pair panels, as the loader binds them for avx512bf16
    for (float v : w) w16.push_back(kernels::bf16_from_float(v));
    packed16.resize(kernels::packed_size_bf16(N, K));
    kernels::pack_linear_bf16(w16.data(), N, K, packed16.data());
    pw = kernels::panels(nullptr, bias.data(), K, N);
    pw.wt_bf16 = packed16.data();
    pw.bf16_input = true;
  }
  // Norm and modulation: three table rows, rows cycling over them in runs.
  std::vector<float> gamma(static_cast<std::size_t>(K)), beta(static_cast<std::size_t>(K)), table(std::size_t(3) * 3 * K);
  rng.fill(gamma, gamma.size(), 0.5f, 1.5f);
  rng.fill(beta, beta.size(), -0.5f, 0.5f);
  rng.fill(table, table.size(), -0.5f, 0.5f);
  std::vector<int> rowt(static_cast<std::size_t>(m));
  for (int r = 0; r < m; ++r) rowt[std::size_t(r)] = (r / 2) % 3;
  kernels::RowNorm norm{gamma.data(), beta.data()};
  if (cs.modulated) norm.table = table.data(), norm.table_ld = 3 * K, norm.shift = K, norm.rowt = rowt.data();
  norm.table_affine = cs.affine;
  std::vector<float> gate(std::size_t(m) * N);
  rng.fill(gate, gate.size(), -2, 2);
  kernels::LinearArgs a;
  a.m = m;
  a.x = x.data();
  a.ldx = cs.ldx;
  a.norm = g.a == kernels::ASide::layernorm ? &norm : nullptr;
  a.w = pw;
  a.e.act = g.act;
  if (tokens) a.e.row_bias = row_bias.data();
  a.e.accumulate = g.store != kernels::Store::store;
  if (g.store == kernels::Store::gated) a.e.gate = gate.data(), a.e.ldg = cs.shared_gate ? 0 : N;
  const int ldy = N + 1;
  std::vector<float> y0(std::size_t(m) * ldy);
  rng.fill(y0, y0.size(), -3, 3);
  for (int r = 0; r < m; ++r) y0[std::size_t(r) * ldy + N] = kSentinel;
  a.ldy = ldy;
  a.n0 = cs.n0, a.n1 = cs.n1, a.ranges = cs.ranges, a.range_stride = cs.stride;

  std::vector<float> got = y0, generic = y0;
  a.y = got.data();
  g.run(a);
  a.y = generic.data();
  kernels::linear(a);

  // The reference: the A side in fp64, then ref::linear. bf16: the A side of
  // kernels::layernorm (the fused A side's bits, the fp32 entries show), so
  // that the reference rounds the same values to bf16, then ref::linear_bf16.
  std::vector<float> an(std::size_t(m) * K);
  for (int r = 0; r < m; ++r) {
    const float* xr = x.data() + std::size_t(r) * cs.ldx;
    if (!a.norm) {
      std::copy(xr, xr + K, an.begin() + std::ptrdiff_t(r) * K);
      continue;
    }
    const float* row = cs.modulated ? table.data() + std::size_t(rowt[std::size_t(r)]) * 3 * K + K : nullptr;
    auto ln = bf16 ? kernels::layernorm : kernels::ref::layernorm;
    if (cs.affine)
      ln(1, K, xr, K, row, row + K, 1e-5f, nullptr, nullptr, 0, an.data() + std::size_t(r) * K, K);
    else
      ln(1, K, xr, K, gamma.data(), beta.data(), 1e-5f, row, row ? row + K : nullptr, 0,
                              an.data() + std::size_t(r) * K, K);
  }
  std::vector<float> want = y0;
  kernels::Epilogue e = a.e;
  for (int rg = 0; rg < cs.ranges; ++rg) {
    const int c0 = cs.n0 + rg * cs.stride, c1 = cs.n1 + rg * cs.stride;
    std::vector<float> wr(std::size_t(c1 - c0) * K);
    for (int n = c0; n < c1; ++n) std::copy_n(w.begin() + std::ptrdiff_t(n) * K, K, wr.begin() + std::ptrdiff_t(n - c0) * K);
    kernels::Epilogue er = e;
    if (er.gate) er.gate += c0;
    (bf16 ? kernels::ref::linear_bf16 : kernels::ref::linear)(m, an.data(), K, wr.data(), c1 - c0, K,
                                                             tokens ? nullptr : bias.data() + c0, er, want.data() + c0, ldy);
  }
  const std::string where = set + (bf16 ? " bf16" : "") + "/" + g.scope + "/" + g.site + " m=" + std::to_string(m) +
                            " K=" + std::to_string(K) + " N=" + std::to_string(N) + " cols [" + std::to_string(cs.n0) +
                            "," + std::to_string(cs.n1) + ") x" + std::to_string(cs.ranges);
  std::size_t diff = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    diff += kernels::test::bits_of(got[i]) != kernels::test::bits_of(generic[i]);
    // An LN'd A side has values of order 1/std; the sum of K products of
    // |a w| <= 0.3 |a| errs by about K roundings of it (the GEMM's bound,
    // tests/kernels/test_gemm.cpp), the LayerNorm by a few ulp of |a|.
    const int r = int(i / std::size_t(ldy)), c = int(i % std::size_t(ldy));
    double mag = 1.0;
    for (int k = 0; k < K; ++k) mag += std::fabs(double(an[std::size_t(r) * K + k])) * 0.3;
    const double tol = 1.13 * (K + 8) * kEps * mag * (g.store == kernels::Store::gated ? 2.0 : 1.0) +
                       4 * kEps * std::fabs(double(y0[i])) + 1e-6;
    const double err = std::fabs(double(got[i]) - double(want[i]));
    if (err <= tol) {  // the common case without building a message
      ++ref_mm.checked;
      ref_mm.worst = std::max(ref_mm.worst, err / tol);
    } else {
      ref_mm.check(got[i], want[i], tol, where + " at row " + std::to_string(r) + " col " + std::to_string(c));
    }
  }
  bits.check(float(diff), 0, 0, where + ": values differing from kernels::linear");
}

}  // namespace

// gen_linears.inc, the generator's list of the same kernels: one row per
// kernel of each set and ISA path (read here only, for this count).
constexpr struct {
  const char* isa;
  const char* set;
} kListed[] = {
#define DFP_GEN_LINEAR(set, isa, scope, site, rows, M, K, N, MR, NV, a, act, store, ldb) {#isa, #set},
#include "gen_linears.inc"
#undef DFP_GEN_LINEAR
    {nullptr, nullptr}};

TEST_CASE("generated kernels: every fixed-shape kernel of the path's generated sets vs the fp64 reference and kernels::linear") {
  struct Path {
    kernels::Isa isa;
    const char* id;
    int lanes;
  };
  const Path paths[] = {
#define DFP_ISA_PATH(id, name, family, arch, flags, lanes, registers, generated) \
  DFP_ISA_SIMD_##family(DFP_ISA_GEN_##generated({kernels::Isa::id, #id, lanes}, ))
#include "kernels/isa.inc"
#undef DFP_ISA_PATH
      {kernels::Isa::scalar, nullptr, 1}};  // the end
  const kernels::Isa tested = test::tested_gen_path();  // this CTest entry's path, or a skip
  const gen::Registry reg = gen::registry();
  int tested_paths = 0;
  for (const Path& p : paths) {
    if (!p.id) continue;  // the end of the list
    const std::string isa = kernels::isa_name(p.isa);
    // The generator's list and the sets' tables hold the same number of kernels.
    int listed = 0, tabled = 0;
    for (const auto& l : kListed) listed += l.isa && std::string(l.isa) == p.id;
    for (int i = 0; i < reg.count; ++i)
      if (isa == reg.sets[i]->isa) tabled += reg.sets[i]->linear_count;
    CHECK_MESSAGE(listed == tabled, isa << ": gen_linears.inc lists " << listed << " kernels, the sets hold " << tabled);
    if (p.isa != tested) continue;
    CAPTURE(isa);
    REQUIRE(tabled > 0);
    int sets = 0;
    for (int i = 0; i < reg.count; ++i) sets += isa == reg.sets[i]->isa;
    CHECK(sets >= test::kMinSetsPerPath);  // the golden and odd sizes at least
    kernels::force_isa(p.isa);  // kernels::linear, the bits to match, on the same path
    kernels::test::Rng rng(17);
    kernels::test::Mismatches ref_mm, bits;
    int n = 0;
    for (int i = 0; i < reg.count; ++i) {
      const blocks::KernelSet& set = *reg.sets[i];
      if (isa != set.isa) continue;
      for (int j = 0; j < set.linear_count; ++j)
        for (const Case& cs : cases_of(set.linears[j], p.lanes)) {
          check_one(set.linears[j], std::string(set.signature) + "/" + isa, cs, rng, ref_mm, bits);
          ++n;
        }
    }
    MESSAGE(isa << ": " << tabled << " kernels, " << n << " cases, worst |err| / tol " << ref_mm.worst);
    DFP_CHECK_MISMATCHES(ref_mm);
    DFP_CHECK_MISMATCHES(bits);
    ++tested_paths;
  }
  kernels::force_isa(kernels::best_isa());
  CHECK(tested_paths == 1);
}

// The avx512bf16 sets (codegen/ --bf16, docs/precision.md): their own CTest
// entry, test_linears_avx512bf16, skipped where the CPU has no AVX512-BF16
// or the build generates no avx512bf16 sets. Each panels kernel on bf16
// k-pair panels against ref::linear_bf16 (bf16-rounded inputs and weights,
// fp32 sums) within the fp32 sum's tolerance and bit for bit against
// kernels::linear's run-time-sized avx512bf16 kernel; on fp32 panels (the
// fp32 part of a model with one part in bf16) bit for bit against
// kernels::linear too. The token MLPs' kernels of these sets are the fp32
// ones (fp32 weights).
TEST_CASE("generated kernels avx512bf16: every kernel of the avx512bf16 sets vs the bf16 reference and kernels::linear") {
  if (!DFP_TEST_BF16_SETS)
    test::skip("this build generates no avx512bf16 kernel sets (DFP_KERNEL_BF16 off, or no avx512 sets)");
  if (!kernels::cpu_has_avx512bf16()) test::skip("this CPU has no AVX512-BF16");
  if (int(kernels::Isa::avx512) > kernels::test::isa_cap()) test::skip("DFP_ISA is below the avx512 path");
  const gen::Registry reg = gen::registry();
  int listed = 0, tabled = 0, sets = 0;
  for (const auto& l : kListed) listed += l.isa && std::string(l.isa) == "avx512bf16";
  for (int i = 0; i < reg.count; ++i)
    if (std::string(reg.sets[i]->isa) == "avx512bf16") tabled += reg.sets[i]->linear_count, ++sets;
  CHECK_MESSAGE(listed == tabled, "gen_linears.inc lists " << listed << " avx512bf16 kernels, the sets hold " << tabled);
  REQUIRE(tabled > 0);
  CHECK(sets >= test::kMinSetsPerPath);
  kernels::force_isa(kernels::Isa::avx512);
  const std::uint64_t calls = kernels::bf16_calls(kernels::Bf16Path::avx512bf16);
  kernels::test::Rng rng(19);
  kernels::test::Mismatches ref_mm, bits;
  int n = 0, n16 = 0;
  for (int i = 0; i < reg.count; ++i) {
    const blocks::KernelSet& set = *reg.sets[i];
    if (std::string(set.isa) != "avx512bf16") continue;
    for (int j = 0; j < set.linear_count; ++j) {
      const blocks::FixedLinear& g = set.linears[j];
      const std::vector<Case> cases = cases_of(g, 16);
      for (const Case& cs : cases) {
        check_one(g, std::string(set.signature) + "/avx512bf16", cs, rng, ref_mm, bits, g.ldb == 0);
        ++n, n16 += g.ldb == 0;
      }
      if (g.ldb == 0) {  // the fallback: fp32 panels
        check_one(g, std::string(set.signature) + "/avx512bf16 fp32 weights", cases.front(), rng, ref_mm, bits);
        ++n;
      }
    }
  }
  MESSAGE("avx512bf16: " << tabled << " kernels, " << n << " cases (" << n16 << " on bf16 panels), worst |err| / tol "
                         << ref_mm.worst);
  DFP_CHECK_MISMATCHES(ref_mm);
  DFP_CHECK_MISMATCHES(bits);
  // kernels::linear, the bits matched, ran the avx512bf16 kernel.
  CHECK(kernels::bf16_calls(kernels::Bf16Path::avx512bf16) > calls);
  kernels::force_isa(kernels::best_isa());
}
