// Internal helpers shared by the readers in model/io/ (not part of the API
// the runtime codes against; tests may use them).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <dfp/error.h>
#include "model/io/tensor.h"

namespace dfp::io::detail {

// ReadLimits::max_bytes as one read spends it.
class Budget {
 public:
  explicit Budget(std::uint64_t max_bytes) : max_(max_bytes) {}
  // Spends n bytes on `what`, or throws dfp::Error "<what>: n bytes would
  // exceed the read budget of max bytes (used already read)" spending nothing.
  void take(std::uint64_t n, const std::string& what);
  // For a std::bad_alloc within the budget: dfp::Error "<what>: cannot
  // allocate n bytes (out of memory)" of the last take (or "<name>: out of memory").
  [[noreturn]] void out_of_memory(const std::string& name) const;

 private:
  std::uint64_t max_, used_ = 0;
  std::string last_what_;
  std::uint64_t last_n_ = 0;
};

// a * b, or false on int64 overflow / negative operands.
bool mul_ok(std::int64_t a, std::int64_t b, std::int64_t* out);
bool add_ok(std::int64_t a, std::int64_t b, std::int64_t* out);

// Product of a shape; false if an extent is negative or the product overflows.
bool checked_numel(const std::vector<std::int64_t>& shape, std::int64_t* out);

// Copies the strided view (element strides, element offset) of `src` into
// `dst` (numel * elem_size bytes, C order). The caller has bounds-checked
// the view; strides must be >= 0.
void strided_copy(const std::uint8_t* src, std::size_t elem_size, std::int64_t offset,
                  const std::vector<std::int64_t>& shape, const std::vector<std::int64_t>& strides,
                  std::uint8_t* dst);

// The largest element index (relative to the offset) the view touches, +1;
// 0 for an empty view. False on overflow or negative strides/extents.
bool view_extent(const std::vector<std::int64_t>& shape, const std::vector<std::int64_t>& strides,
                 std::int64_t* out);

// "module.a.b" -> "a.b"; other keys unchanged.
std::string strip_module(const std::string& key);

// Python-ish quoting for messages: 'abc' with control characters escaped.
std::string quote(const std::string& s);

// IEEE half / bfloat16 bits -> float, exactly.
float half_to_float(std::uint16_t h);
float bf16_to_float(std::uint16_t h);

}  // namespace dfp::io::detail
