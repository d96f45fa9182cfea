#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "model/io/detail.h"
#include "tests/io/io_test_util.h"

using namespace dfp::io;
using dfp::io::test::error_of;

namespace {

RawTensor make(DType dt, std::vector<std::int64_t> shape, std::vector<std::uint8_t> bytes) {
  RawTensor t;
  t.dtype = dt;
  t.shape = std::move(shape);
  t.bytes = std::move(bytes);
  return t;
}

template <typename T>
RawTensor make_of(DType dt, std::vector<std::int64_t> shape, const std::vector<T>& v) {
  return make(dt, std::move(shape), dfp::io::test::raw_bytes(v));
}

// Reference half -> double from the definition.
double half_ref(std::uint16_t h) {
  const int sign = h >> 15, exp = (h >> 10) & 31, mant = h & 1023;
  double v = exp == 0 ? std::ldexp(mant, -24) : std::ldexp(1024 + mant, exp - 25);
  if (exp == 31) v = mant ? std::numeric_limits<double>::quiet_NaN() : std::numeric_limits<double>::infinity();
  return sign ? -v : v;
}

std::uint32_t bits_of(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

}  // namespace

TEST_CASE("dtype names and sizes") {
  CHECK(std::string(dtype_name(DType::f32)) == "f32");
  CHECK(std::string(dtype_name(DType::f64)) == "f64");
  CHECK(std::string(dtype_name(DType::f16)) == "f16");
  CHECK(std::string(dtype_name(DType::bf16)) == "bf16");
  CHECK(std::string(dtype_name(DType::i64)) == "i64");
  CHECK(std::string(dtype_name(DType::i32)) == "i32");
  CHECK(std::string(dtype_name(DType::i16)) == "i16");
  CHECK(std::string(dtype_name(DType::i8)) == "i8");
  CHECK(std::string(dtype_name(DType::u8)) == "u8");
  CHECK(std::string(dtype_name(DType::boolean)) == "bool");
  CHECK(dtype_size(DType::f32) == 4);
  CHECK(dtype_size(DType::f64) == 8);
  CHECK(dtype_size(DType::f16) == 2);
  CHECK(dtype_size(DType::bf16) == 2);
  CHECK(dtype_size(DType::i64) == 8);
  CHECK(dtype_size(DType::i32) == 4);
  CHECK(dtype_size(DType::i16) == 2);
  CHECK(dtype_size(DType::i8) == 1);
  CHECK(dtype_size(DType::u8) == 1);
  CHECK(dtype_size(DType::boolean) == 1);
}

TEST_CASE("numel and shape_str") {
  RawTensor t;
  t.shape = {3, 4};
  CHECK(t.numel() == 12);
  t.shape = {};
  CHECK(t.numel() == 1);
  t.shape = {5, 0, 2};
  CHECK(t.numel() == 0);
  CHECK(shape_str({3, 4}) == "[3, 4]");
  CHECK(shape_str({7}) == "[7]");
  CHECK(shape_str({}) == "[]");
}

TEST_CASE("f16 widening is exact for all 65536 values") {
  std::vector<std::uint16_t> all(65536);
  for (int i = 0; i < 65536; ++i) all[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(i);
  const RawTensor t = make_of(DType::f16, {65536}, all);
  const std::vector<float> f = t.to_f32();
  const std::vector<double> d = t.to_f64();
  REQUIRE(f.size() == 65536);
  int bad = 0;
  for (int i = 0; i < 65536; ++i) {
    const double ref = half_ref(static_cast<std::uint16_t>(i));
    const float got = f[static_cast<std::size_t>(i)];
    if (std::isnan(ref)) {
      if (!std::isnan(got) || !std::isnan(d[static_cast<std::size_t>(i)])) ++bad;
    } else if (static_cast<double>(got) != ref || d[static_cast<std::size_t>(i)] != ref ||
               std::signbit(got) != std::signbit(ref)) {
      ++bad;
    }
  }
  CHECK(bad == 0);
  CHECK(f[0x3c00] == 1.0f);
  CHECK(f[0xc000] == -2.0f);
  CHECK(f[0x0001] == std::ldexp(1.0f, -24));   // smallest subnormal
  CHECK(f[0x03ff] == std::ldexp(1023.0f, -24));  // largest subnormal
  CHECK(f[0x0400] == std::ldexp(1.0f, -14));   // smallest normal
  CHECK(f[0x7bff] == 65504.0f);
  CHECK(f[0x7c00] == std::numeric_limits<float>::infinity());
  CHECK(f[0xfc00] == -std::numeric_limits<float>::infinity());
  CHECK(std::isnan(f[0x7e00]));
  CHECK(bits_of(f[0x7e00]) == 0x7fc00000u);
  CHECK(bits_of(f[0x8000]) == 0x80000000u);  // -0
}

TEST_CASE("bf16 widening is exact") {
  const std::vector<std::uint16_t> v = {0x3f80, 0xc040, 0x0001, 0x8001, 0x7f80, 0xff80, 0x7fc0, 0x0000, 0x8000, 0x7f7f};
  const std::vector<float> f = make_of(DType::bf16, {10}, v).to_f32();
  for (std::size_t i = 0; i < v.size(); ++i) CHECK(bits_of(f[i]) == static_cast<std::uint32_t>(v[i]) << 16);
  CHECK(f[0] == 1.0f);
  CHECK(f[1] == -3.0f);
  CHECK(f[2] == std::ldexp(1.0f, -133));
  CHECK(std::isinf(f[4]));
  CHECK(std::isnan(f[6]));
  const std::vector<double> d = make_of(DType::bf16, {10}, v).to_f64();
  CHECK(d[2] == std::ldexp(1.0, -133));
}

TEST_CASE("to_f32 / to_f64 of the other dtypes") {
  CHECK(make_of<float>(DType::f32, {3}, {1.5f, -2.0f, 1e-30f}).to_f64() == std::vector<double>{1.5, -2.0, static_cast<double>(1e-30f)});
  CHECK(make_of<double>(DType::f64, {2}, {0.1, -1e300}).to_f64() == std::vector<double>{0.1, -1e300});
  CHECK(make_of<double>(DType::f64, {1}, {0.1}).to_f32() == std::vector<float>{0.1f});
  CHECK(make_of<std::int64_t>(DType::i64, {3}, {-7, 0, 1LL << 40}).to_f64() == std::vector<double>{-7, 0, 1099511627776.0});
  CHECK(make_of<std::int32_t>(DType::i32, {2}, {-3, 100000}).to_f32() == std::vector<float>{-3, 100000});
  CHECK(make_of<std::int16_t>(DType::i16, {2}, {-32768, 32767}).to_f32() == std::vector<float>{-32768, 32767});
  CHECK(make_of<std::int8_t>(DType::i8, {2}, {-128, 127}).to_f32() == std::vector<float>{-128, 127});
  CHECK(make_of<std::uint8_t>(DType::u8, {2}, {0, 255}).to_f32() == std::vector<float>{0, 255});
  CHECK(make_of<std::uint8_t>(DType::boolean, {3}, {0, 1, 2}).to_f32() == std::vector<float>{0, 1, 1});
}

TEST_CASE("strided copy") {
  // 2x3 view of a 1-d storage 0..9 with offset 1 and strides (1, 2): a transpose.
  std::vector<float> st(10);
  for (int i = 0; i < 10; ++i) st[static_cast<std::size_t>(i)] = static_cast<float>(i);
  std::vector<float> out(6);
  detail::strided_copy(reinterpret_cast<const std::uint8_t*>(st.data()), 4, 1, {2, 3}, {1, 2},
                       reinterpret_cast<std::uint8_t*>(out.data()));
  CHECK(out == std::vector<float>{1, 3, 5, 2, 4, 6});
  std::int64_t ext = 0;
  CHECK(detail::view_extent({2, 3}, {1, 2}, &ext));
  CHECK(ext == 6);
  CHECK(detail::view_extent({4, 0}, {1, 1}, &ext));
  CHECK(ext == 0);
  CHECK_FALSE(detail::view_extent({2}, {-1}, &ext));
  CHECK_FALSE(detail::view_extent({1LL << 40, 1LL << 40}, {1LL << 40, 1}, &ext));
}

TEST_CASE("read_file of a missing file") {
  CHECK(error_of([] { read_file("/nonexistent/dfp_io_x.bin"); }) ==
        "/nonexistent/dfp_io_x.bin: cannot open: No such file or directory");
}
