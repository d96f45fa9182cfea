// ISA names, CPU support, forcing, DFP_ISA and the per-path call counters.
#include <stdexcept>

#include "kernel_test_util.h"

namespace dfp::kernels::test {
namespace {

std::string supported_list(std::uint32_t mask) {
  std::string s;
  for (int i = 0; i < kIsaCount; ++i) {
    if (!(mask & (1u << i))) continue;
    if (!s.empty()) s += ", ";
    s += isa_name(Isa(i));
  }
  return s;
}

// One cheap call of each kernel.
void call_every_kernel() {
  alignas(64) float wt[16 * 2] = {};
  float x[2] = {1, 2}, y[4] = {}, row[4] = {1, 2, 3, 4}, scratch[2];
  std::uint8_t mask[2] = {0, 1};
  PackedLinear w{wt, nullptr, 2, 3, 16};
  gemm(1, x, 2, w, Epilogue{}, y, 3, 0, 3);
  layernorm(1, 4, row, 4, nullptr, nullptr, 1e-5f, nullptr, nullptr, 0, y, 4);
  activate(Act::silu, 4, row);
  exp(4, row, y);
  softmax(4, row);
  attention(1, 2, 1, 2, 1.0f, row, 2, row, 2, row, 2, mask, y, 2, 0, 1, scratch);
}

}  // namespace

TEST_CASE("isa names round-trip and unknown names are rejected") {
  for (int i = 0; i < kIsaCount; ++i) {
    Isa got = Isa::scalar;
    CHECK(parse_isa(isa_name(Isa(i)), &got));
    CHECK(got == Isa(i));
  }
  CHECK(std::string(isa_name(Isa::sse42)) == "sse4.2");
  CHECK(std::string(isa_name(Isa::avx512)) == "avx512");
  CHECK(std::string(isa_name(Isa::neon)) == "neon");
  Isa untouched = Isa::avx2;
  CHECK_FALSE(parse_isa("AVX2", &untouched));
  CHECK_FALSE(parse_isa("sse42", &untouched));
  CHECK_FALSE(parse_isa("", &untouched));
  CHECK_FALSE(parse_isa(nullptr, &untouched));
  CHECK(untouched == Isa::avx2);
  CHECK(std::string(isa_name(Isa(7))) == "unknown");
}

TEST_CASE("supported paths: scalar always, best is the highest") {
  CHECK(isa_supported(Isa::scalar));
  CHECK_FALSE(isa_supported(Isa(-1)));
  CHECK_FALSE(isa_supported(Isa(kIsaCount)));
  const std::uint32_t mask = supported_isa_mask();
  int highest = 0;
  for (int i = 0; i < kIsaCount; ++i) {
    CHECK(isa_supported(Isa(i)) == bool(mask & (1u << i)));
    if (isa_supported(Isa(i))) highest = i;
  }
  CHECK(best_isa() == Isa(highest));
#if defined(__x86_64__) && defined(__GNUC__)
  // Cross-check the cpuid/xgetbv detection against the compiler's.
  CHECK(isa_supported(Isa::sse42) == bool(__builtin_cpu_supports("sse4.2")));
  CHECK(isa_supported(Isa::avx2) == bool(__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")));
  CHECK(isa_supported(Isa::avx512) ==
        bool(__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl")));
  CHECK_FALSE(isa_supported(Isa::neon));
#elif defined(__aarch64__)
  // Advanced SIMD is part of Armv8-A: NEON is there, and it is the best path.
  CHECK(isa_supported(Isa::neon));
  CHECK(best_isa() == Isa::neon);
  CHECK(mask == ((1u << int(Isa::scalar)) | (1u << int(Isa::neon))));
#endif
  MESSAGE("supported here: ", supported_list(mask), "; best: ", std::string(isa_name(best_isa())));
}

TEST_CASE("DFP_ISA values: default, names, exact error messages") {
  const std::uint32_t mask = supported_isa_mask();
  CHECK(isa_from_env(nullptr) == best_isa());
  CHECK(isa_from_env("") == best_isa());
  CHECK(isa_from_env("scalar") == Isa::scalar);
  for (int i = 0; i < kIsaCount; ++i) {
    if (isa_supported(Isa(i))) CHECK(isa_from_env(isa_name(Isa(i))) == Isa(i));
  }
  CHECK_THROWS_WITH_AS(isa_from_env("bogus"),
                       ("DFP_ISA=\"bogus\" names no ISA path (known: scalar, sse4.2, avx2, avx512, neon; supported here: " +
                        supported_list(mask) + ")")
                           .c_str(),
                       std::runtime_error);
  // The unsupported branch, reachable on any machine through the mask.
  const std::uint32_t small = (1u << int(Isa::scalar)) | (1u << int(Isa::sse42));
  CHECK(isa_from_env(nullptr, small) == Isa::sse42);
  CHECK_THROWS_WITH_AS(isa_from_env("avx512", small),
                       "DFP_ISA=\"avx512\": the avx512 path is not supported here (supported here: scalar, sse4.2)",
                       std::runtime_error);
  for (int i = 0; i < kIsaCount; ++i) {
    if (isa_supported(Isa(i))) continue;
    const std::string name = isa_name(Isa(i));
    CHECK_THROWS_WITH_AS(isa_from_env(name.c_str()),
                         ("DFP_ISA=\"" + name + "\": the " + name + " path is not supported here (supported here: " +
                          supported_list(mask) + ")")
                             .c_str(),
                         std::runtime_error);
  }
}

TEST_CASE("force_isa: exact error messages; the path it names serves every kernel") {
  const std::string list = supported_list(supported_isa_mask());
  CHECK_THROWS_WITH_AS(force_isa(Isa(7)), ("force_isa(Isa(7)): no such ISA path (supported here: " + list + ")").c_str(),
                       std::invalid_argument);
  for (int i = 0; i < kIsaCount; ++i) {
    if (isa_supported(Isa(i))) continue;
    const std::string name = isa_name(Isa(i));
    CHECK_THROWS_WITH_AS(force_isa(Isa(i)),
                         ("force_isa(" + name + "): the " + name + " path is not supported here (supported here: " +
                          list + ")")
                             .c_str(),
                         std::invalid_argument);
  }
  for_each_isa([&](Isa isa) {
    const std::uint64_t before = isa_calls(isa);
    call_every_kernel();
    CHECK(isa_calls(isa) - before == 6);
  });
}

// Run by CTest with DFP_ISA set (tests/kernels/CMakeLists.txt) and this test
// case alone, so that nothing has forced a path before the first use.
TEST_CASE("DFP_ISA environment variable at first use") {
  const char* value = std::getenv("DFP_ISA");
  if (!value) {
    MESSAGE("DFP_ISA not set: nothing to check");
    return;
  }
  if (forced_by_tests()) {
    MESSAGE("a path was forced before this test: run it alone (-tc=\"DFP_ISA*\") to check DFP_ISA");
    return;
  }
  Isa want;
  if (parse_isa(value, &want) && isa_supported(want)) {
    CHECK(active_isa() == want);
    const std::uint64_t before = isa_calls(want);
    call_every_kernel();
    CHECK(isa_calls(want) - before == 6);
  } else {
    std::string expected;
    try {
      isa_from_env(value);
    } catch (const std::runtime_error& e) {
      expected = e.what();
    }
    REQUIRE_FALSE(expected.empty());
    CHECK_THROWS_WITH_AS(active_isa(), expected.c_str(), std::runtime_error);
    CHECK_THROWS_WITH_AS(call_every_kernel(), expected.c_str(), std::runtime_error);
    MESSAGE("DFP_ISA=", std::string(value), " rejected with: ", expected);
    // force_isa still works and wins over the bad variable.
    force_isa(Isa::scalar);
    CHECK(active_isa() == Isa::scalar);
    call_every_kernel();
  }
}

}  // namespace dfp::kernels::test
