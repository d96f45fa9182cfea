// A tensor as read from a file: dtype, shape and its bytes, C-contiguous,
// little-endian. The readers in model/io/ produce these.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

namespace dfp::io {

enum class DType : int { f32, f64, f16, bf16, i64, i32, i16, i8, u8, boolean };

const char* dtype_name(DType t);      // "f32", "f64", "f16", "bf16", "i64", ... "bool"
std::size_t dtype_size(DType t);

struct RawTensor {
  DType dtype = DType::f32;
  std::vector<std::int64_t> shape;
  std::vector<std::uint8_t> bytes;    // numel * dtype_size, C order

  std::int64_t numel() const;
  // The values widened to float32 (f32, f16, bf16, f64; bool/ints as their value).
  std::vector<float> to_f32() const;
  std::vector<double> to_f64() const;
};

// "[3, 4]"
std::string shape_str(const std::vector<std::int64_t>& shape);

// The size products of the project, checked: numel(shape) x elem_size, or a
// product of counts (a buffer's rows x columns x sizeof). dfp::Error
// "<what>: shape [...] x 4 bytes overflows" / "<what>: 65536 x ... overflows"
// when an extent is negative or the product exceeds 2^63 - 1; every reader
// sizes tensors with it.
std::uint64_t checked_bytes(const std::vector<std::int64_t>& shape, std::size_t elem_size, const std::string& what);
std::uint64_t checked_product(std::initializer_list<std::uint64_t> factors, const std::string& what);

using TensorMap = std::map<std::string, RawTensor>;

}  // namespace dfp::io
