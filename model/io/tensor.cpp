#include <cstdint>
#include <cstring>
#include <sstream>

#include "model/io/detail.h"
#include <dfp/error.h>
#include "model/io/tensor.h"

namespace dfp::io {

const char* dtype_name(DType t) {
  switch (t) {
    case DType::f32: return "f32";
    case DType::f64: return "f64";
    case DType::f16: return "f16";
    case DType::bf16: return "bf16";
    case DType::i64: return "i64";
    case DType::i32: return "i32";
    case DType::i16: return "i16";
    case DType::i8: return "i8";
    case DType::u8: return "u8";
    case DType::boolean: return "bool";
  }
  return "?";
}

std::size_t dtype_size(DType t) {
  switch (t) {
    case DType::f64:
    case DType::i64: return 8;
    case DType::f32:
    case DType::i32: return 4;
    case DType::f16:
    case DType::bf16:
    case DType::i16: return 2;
    case DType::i8:
    case DType::u8:
    case DType::boolean: return 1;
  }
  return 0;
}

std::int64_t RawTensor::numel() const {
  std::int64_t n = 1;
  for (std::int64_t d : shape) n *= d;
  return n;
}

namespace {

template <typename T>
T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

template <typename Out>
std::vector<Out> widen(const RawTensor& t) {
  const std::size_t es = dtype_size(t.dtype);
  const std::size_t n = t.bytes.size() / es;
  std::vector<Out> out(n);
  const std::uint8_t* p = t.bytes.data();
  for (std::size_t i = 0; i < n; ++i, p += es) {
    switch (t.dtype) {
      case DType::f32: out[i] = static_cast<Out>(load<float>(p)); break;
      case DType::f64: out[i] = static_cast<Out>(load<double>(p)); break;
      case DType::f16: out[i] = static_cast<Out>(detail::half_to_float(load<std::uint16_t>(p))); break;
      case DType::bf16: out[i] = static_cast<Out>(detail::bf16_to_float(load<std::uint16_t>(p))); break;
      case DType::i64: out[i] = static_cast<Out>(load<std::int64_t>(p)); break;
      case DType::i32: out[i] = static_cast<Out>(load<std::int32_t>(p)); break;
      case DType::i16: out[i] = static_cast<Out>(load<std::int16_t>(p)); break;
      case DType::i8: out[i] = static_cast<Out>(load<std::int8_t>(p)); break;
      case DType::u8: out[i] = static_cast<Out>(*p); break;
      case DType::boolean: out[i] = *p ? Out(1) : Out(0); break;
    }
  }
  return out;
}

}  // namespace

std::vector<float> RawTensor::to_f32() const { return widen<float>(*this); }
std::vector<double> RawTensor::to_f64() const { return widen<double>(*this); }

std::string shape_str(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  return s + "]";
}

std::uint64_t checked_bytes(const std::vector<std::int64_t>& shape, std::size_t elem_size, const std::string& what) {
  std::int64_t numel = 0, bytes = 0;
  if (!detail::checked_numel(shape, &numel) || !detail::mul_ok(numel, static_cast<std::int64_t>(elem_size), &bytes))
    throw Error(what + ": shape " + shape_str(shape) + " x " + std::to_string(elem_size) + " bytes overflows");
  return static_cast<std::uint64_t>(bytes);
}

std::uint64_t checked_product(std::initializer_list<std::uint64_t> factors, const std::string& what) {
  std::int64_t p = 1;
  for (std::uint64_t f : factors)
    if (f > std::uint64_t(INT64_MAX) || !detail::mul_ok(p, static_cast<std::int64_t>(f), &p)) {
      std::string s;
      for (std::uint64_t g : factors) s += (s.empty() ? "" : " x ") + std::to_string(g);
      throw Error(what + ": " + s + " overflows");
    }
  return static_cast<std::uint64_t>(p);
}

namespace detail {

void Budget::take(std::uint64_t n, const std::string& what) {
  if (n > max_ - used_)
    throw Error(what + ": " + std::to_string(n) + " bytes would exceed the read budget of " + std::to_string(max_) +
                " bytes (" + std::to_string(used_) + " already read)");
  used_ += n;
  last_what_ = what;
  last_n_ = n;
}

void Budget::out_of_memory(const std::string& name) const {
  if (last_what_.empty()) throw Error(name + ": out of memory");
  throw Error(last_what_ + ": cannot allocate " + std::to_string(last_n_) + " bytes (out of memory)");
}

bool mul_ok(std::int64_t a, std::int64_t b, std::int64_t* out) {
  if (a < 0 || b < 0) return false;
  return !__builtin_mul_overflow(a, b, out);
}

bool add_ok(std::int64_t a, std::int64_t b, std::int64_t* out) {
  if (a < 0 || b < 0) return false;
  return !__builtin_add_overflow(a, b, out);
}

bool checked_numel(const std::vector<std::int64_t>& shape, std::int64_t* out) {
  std::int64_t n = 1;
  for (std::int64_t d : shape)
    if (!mul_ok(n, d, &n)) return false;
  *out = n;
  return true;
}

bool view_extent(const std::vector<std::int64_t>& shape, const std::vector<std::int64_t>& strides,
                 std::int64_t* out) {
  if (shape.size() != strides.size()) return false;
  std::int64_t last = 0;
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (shape[i] < 0 || strides[i] < 0) return false;
    if (shape[i] == 0) {
      *out = 0;
      // still validate the remaining extents
      for (std::size_t j = i; j < shape.size(); ++j)
        if (shape[j] < 0 || strides[j] < 0) return false;
      return true;
    }
    std::int64_t span;
    if (!mul_ok(shape[i] - 1, strides[i], &span) || !add_ok(last, span, &last)) return false;
  }
  return add_ok(last, 1, out);
}

void strided_copy(const std::uint8_t* src, std::size_t es, std::int64_t offset,
                  const std::vector<std::int64_t>& shape, const std::vector<std::int64_t>& strides,
                  std::uint8_t* dst) {
  std::int64_t n = 1;
  for (std::int64_t d : shape) n *= d;
  if (n == 0) return;
  const std::size_t nd = shape.size();
  // Contiguous (C order)? One memcpy.
  bool contiguous = true;
  std::int64_t expect = 1;
  for (std::size_t i = nd; i-- > 0;) {
    if (shape[i] != 1 && strides[i] != expect) contiguous = false;
    expect *= shape[i];
  }
  if (contiguous) {
    std::memcpy(dst, src + static_cast<std::size_t>(offset) * es, static_cast<std::size_t>(n) * es);
    return;
  }
  // Odometer over all but the last dimension; the innermost run is copied
  // element by element (or as a block when its stride is 1).
  const std::int64_t inner = nd ? shape[nd - 1] : 1;
  const std::int64_t inner_stride = nd ? strides[nd - 1] : 1;
  std::vector<std::int64_t> idx(nd ? nd - 1 : 0, 0);
  std::int64_t base = offset;
  std::size_t out = 0;
  const std::int64_t outer = n / inner;
  for (std::int64_t o = 0; o < outer; ++o) {
    if (inner_stride == 1) {
      std::memcpy(dst + out, src + static_cast<std::size_t>(base) * es, static_cast<std::size_t>(inner) * es);
      out += static_cast<std::size_t>(inner) * es;
    } else {
      for (std::int64_t k = 0; k < inner; ++k) {
        std::memcpy(dst + out, src + static_cast<std::size_t>(base + k * inner_stride) * es, es);
        out += es;
      }
    }
    for (std::size_t d = idx.size(); d-- > 0;) {
      base += strides[d];
      if (++idx[d] < shape[d]) break;
      base -= strides[d] * shape[d];
      idx[d] = 0;
    }
  }
}

std::string strip_module(const std::string& key) {
  static const std::string prefix = "module.";
  if (key.size() > prefix.size() && key.compare(0, prefix.size(), prefix) == 0)
    return key.substr(prefix.size());
  return key;
}

std::string quote(const std::string& s) {
  // Like Python's repr(): single quotes unless the text holds one and no double quote.
  const char q = s.find('\'') != std::string::npos && s.find('"') == std::string::npos ? '"' : '\'';
  std::string out(1, q);
  for (unsigned char c : s) {
    if (c == static_cast<unsigned char>(q) || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20 || c == 0x7f) {
      static const char* hex = "0123456789abcdef";
      if (c == '\n') {
        out += "\\n";
      } else {
        out += "\\x";
        out += hex[c >> 4];
        out += hex[c & 15];
      }
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + q;
}

float half_to_float(std::uint16_t h) {
  const std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000u) << 16;
  const std::uint32_t exp = (h >> 10) & 0x1fu;
  std::uint32_t mant = h & 0x3ffu;
  std::uint32_t bits;
  if (exp == 0) {
    if (mant == 0) {
      bits = sign;
    } else {  // subnormal: normalise
      int e = -1;
      do {
        ++e;
        mant <<= 1;
      } while ((mant & 0x400u) == 0);
      bits = sign | (static_cast<std::uint32_t>(127 - 15 - e) << 23) | ((mant & 0x3ffu) << 13);
    }
  } else if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (mant << 13);  // inf / nan (payload kept)
  } else {
    bits = sign | ((exp + 127 - 15) << 23) | (mant << 13);
  }
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

float bf16_to_float(std::uint16_t h) {
  const std::uint32_t bits = static_cast<std::uint32_t>(h) << 16;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

}  // namespace detail
}  // namespace dfp::io
