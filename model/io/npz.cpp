// NumPy .npz (a zip of .npy members) reader and writer.
//
// .npy: "\x93NUMPY", major, minor, header length (u16 for 1.x, u32 for
// 2.x/3.x), the header (a Python dict literal {'descr': ..., 'fortran_order':
// ..., 'shape': (...)} padded with spaces and ended by '\n'), then the data.
// The header is read by a small strict parser of Python literals (strings,
// ints, True/False/None, tuples, lists, dicts), never evaluated.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <new>

#include "model/io/detail.h"
#include "model/io/readers.h"
#include "model/io/zip_archive.h"

namespace dfp::io {

namespace {

// A dict entry. Not std::pair<std::string, Lit>: a pair of an incomplete type
// is ill-formed, and clang with libstdc++ rejects it (gcc accepts it).
struct LitField;

struct Lit {
  enum Kind { str, integer, boolean, none, tuple, list, dict } kind = none;
  std::string s;
  std::int64_t i = 0;
  std::vector<Lit> items;       // tuple / list
  std::vector<LitField> fields;  // dict (string keys only)
};

struct LitField {
  std::string key;
  Lit value;
};

class LitParser {
 public:
  LitParser(const std::string& text, std::string where) : t_(text), where_(std::move(where)) {}

  Lit parse_header() {
    ws();
    Lit v = value(0);
    ws();
    if (p_ != t_.size()) fail("unexpected " + describe() + " after the dict");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    std::string shown = t_.substr(0, 160);
    while (!shown.empty() && (shown.back() == ' ' || shown.back() == '\n')) shown.pop_back();
    throw Error(where_ + ": bad .npy header at column " + std::to_string(p_) + ": " + what + " in " +
                detail::quote(shown) + (t_.size() > 160 ? "..." : ""));
  }
  std::string describe() const {
    if (p_ >= t_.size()) return "end of header";
    return "character " + detail::quote(std::string(1, t_[p_]));
  }
  void ws() {
    while (p_ < t_.size() && (t_[p_] == ' ' || t_[p_] == '\t' || t_[p_] == '\n' || t_[p_] == '\r')) ++p_;
  }
  bool eat(char c) {
    ws();
    if (p_ < t_.size() && t_[p_] == c) {
      ++p_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!eat(c)) fail(std::string("expected '") + c + "', found " + describe());
  }
  bool word(const char* w) {
    const std::size_t n = std::strlen(w);
    if (t_.compare(p_, n, w) != 0) return false;
    const std::size_t e = p_ + n;
    if (e < t_.size() && (std::isalnum(static_cast<unsigned char>(t_[e])) || t_[e] == '_')) return false;
    p_ = e;
    return true;
  }

  std::string string_lit() {
    const char q = t_[p_++];
    std::string s;
    while (true) {
      if (p_ >= t_.size()) fail("unterminated string");
      const char c = t_[p_++];
      if (c == q) break;
      if (c == '\n') fail("newline in string");
      if (c == '\\') {
        if (p_ >= t_.size()) fail("unterminated string");
        const char e = t_[p_++];
        if (e == '\\' || e == '\'' || e == '"') s += e;
        else fail("unsupported escape in string");
      } else {
        s += c;
      }
    }
    return s;
  }

  Lit value(int depth) {
    if (depth > 32) fail("nesting too deep");
    ws();
    if (p_ >= t_.size()) fail("expected a value, found end of header");
    Lit v;
    const char c = t_[p_];
    if (c == '\'' || c == '"') {
      v.kind = Lit::str;
      v.s = string_lit();
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      v.kind = Lit::integer;
      bool neg = false;
      if (c == '-') {
        neg = true;
        ++p_;
      }
      if (p_ >= t_.size() || t_[p_] < '0' || t_[p_] > '9') fail("expected a digit, found " + describe());
      std::int64_t n = 0;
      while (p_ < t_.size() && t_[p_] >= '0' && t_[p_] <= '9') {
        if (__builtin_mul_overflow(n, 10, &n) || __builtin_add_overflow(n, t_[p_] - '0', &n))
          fail("integer too large");
        ++p_;
      }
      if (p_ < t_.size() && t_[p_] == 'L') ++p_;  // Python 2 long suffix
      v.i = neg ? -n : n;
    } else if (word("True")) {
      v.kind = Lit::boolean;
      v.i = 1;
    } else if (word("False")) {
      v.kind = Lit::boolean;
    } else if (word("None")) {
      v.kind = Lit::none;
    } else if (c == '(' || c == '[') {
      const char close = c == '(' ? ')' : ']';
      v.kind = c == '(' ? Lit::tuple : Lit::list;
      ++p_;
      bool comma = false;
      while (!eat(close)) {
        if (!v.items.empty() && !comma) fail(std::string("expected ',' or '") + close + "', found " + describe());
        v.items.push_back(value(depth + 1));
        comma = eat(',');
      }
      if (v.kind == Lit::tuple && v.items.size() == 1 && !comma) v = v.items[0];  // (x) is x
    } else if (c == '{') {
      v.kind = Lit::dict;
      ++p_;
      bool comma = false;
      while (!eat('}')) {
        if (!v.fields.empty() && !comma) fail("expected ',' or '}', found " + describe());
        ws();
        if (p_ >= t_.size() || (t_[p_] != '\'' && t_[p_] != '"')) fail("expected a string key, found " + describe());
        std::string k = string_lit();
        expect(':');
        v.fields.push_back(LitField{std::move(k), value(depth + 1)});
        comma = eat(',');
      }
    } else {
      fail("unexpected " + describe());
    }
    return v;
  }

  const std::string& t_;
  std::string where_;
  std::size_t p_ = 0;
};

struct NpyType {
  DType dtype;
  bool big_endian;
};

// descr string -> dtype; false for dtypes RawTensor cannot hold.
bool npy_type(const std::string& d, NpyType* out) {
  if (d.size() != 3) return false;
  const char order = d[0];
  const std::string code = d.substr(1);
  struct Code {
    const char* code;
    DType dtype;
  };
  static const Code codes[] = {{"f4", DType::f32}, {"f8", DType::f64}, {"f2", DType::f16}, {"i8", DType::i64},
                               {"i4", DType::i32}, {"i2", DType::i16}, {"i1", DType::i8},  {"u1", DType::u8},
                               {"b1", DType::boolean}};
  for (const Code& c : codes) {
    if (code != c.code) continue;
    const bool one = dtype_size(c.dtype) == 1;
    if (order == '<' || order == '=' || (order == '|' && one)) {
      *out = {c.dtype, false};
      return true;
    }
    if (order == '>') {
      *out = {c.dtype, !one};
      return true;
    }
    return false;
  }
  return false;
}

const char* npy_descr(DType t) {
  switch (t) {
    case DType::f32: return "<f4";
    case DType::f64: return "<f8";
    case DType::f16: return "<f2";
    case DType::i64: return "<i8";
    case DType::i32: return "<i4";
    case DType::i16: return "<i2";
    case DType::i8: return "|i1";
    case DType::u8: return "|u1";
    case DType::boolean: return "|b1";
    case DType::bf16: return nullptr;
  }
  return nullptr;
}

// Parses one .npy member; false when its dtype is one RawTensor cannot hold.
bool read_npy(const std::vector<std::uint8_t>& m, const std::string& where, RawTensor* out) {
  static const std::uint8_t magic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};
  if (m.size() < 10 || std::memcmp(m.data(), magic, 6) != 0)
    throw Error(where + ": not a .npy member (no \\x93NUMPY magic)");
  const unsigned major = m[6], minor = m[7];
  if (major < 1 || major > 3)
    throw Error(where + ": unsupported .npy version " + std::to_string(major) + "." + std::to_string(minor) +
                " (1.0, 2.0 and 3.0 are supported)");
  std::size_t pre = major == 1 ? 10 : 12;
  if (m.size() < pre) throw Error(where + ": .npy member of " + std::to_string(m.size()) + " bytes has no header");
  std::uint64_t hlen = m[8] | (static_cast<std::uint64_t>(m[9]) << 8);
  if (major > 1) hlen |= (static_cast<std::uint64_t>(m[10]) << 16) | (static_cast<std::uint64_t>(m[11]) << 24);
  if (hlen > m.size() - pre)
    throw Error(where + ": .npy header length " + std::to_string(hlen) + " exceeds the member size " +
                std::to_string(m.size()));
  // numpy.load refuses headers over 10000 bytes unless told the file is
  // trusted; real ones are under 200. A larger one only costs memory (the
  // parser holds every item of a 16 MB header that deflates to 16 KB).
  constexpr std::uint64_t kMaxHeader = 10000;
  if (hlen > kMaxHeader)
    throw Error(where + ": .npy header length " + std::to_string(hlen) + " exceeds " + std::to_string(kMaxHeader) +
                " bytes (numpy.load's limit for untrusted files)");
  const std::string text(reinterpret_cast<const char*>(m.data() + pre), static_cast<std::size_t>(hlen));
  const Lit h = LitParser(text, where).parse_header();
  if (h.kind != Lit::dict) throw Error(where + ": bad .npy header: not a dict: " + detail::quote(text.substr(0, 160)));
  const Lit* descr = nullptr;
  const Lit* fortran = nullptr;
  const Lit* shape = nullptr;
  for (const auto& [k, v] : h.fields) {
    const Lit** slot = k == "descr" ? &descr : k == "fortran_order" ? &fortran : k == "shape" ? &shape : nullptr;
    if (!slot) throw Error(where + ": bad .npy header: unexpected key " + detail::quote(k));
    if (*slot) throw Error(where + ": bad .npy header: key " + detail::quote(k) + " given twice");
    *slot = &v;
  }
  if (!descr || !fortran || !shape)
    throw Error(where + ": bad .npy header: missing key '" +
                std::string(!descr ? "descr" : !fortran ? "fortran_order" : "shape") + "'");
  if (fortran->kind != Lit::boolean) throw Error(where + ": bad .npy header: 'fortran_order' is not True or False");
  if (shape->kind != Lit::tuple) throw Error(where + ": bad .npy header: 'shape' is not a tuple");
  std::vector<std::int64_t> dims;
  for (const Lit& d : shape->items) {
    if (d.kind != Lit::integer || d.i < 0)
      throw Error(where + ": bad .npy header: 'shape' is not a tuple of non-negative integers");
    dims.push_back(d.i);
  }
  if (descr->kind == Lit::list) return false;  // structured dtype
  if (descr->kind != Lit::str) throw Error(where + ": bad .npy header: 'descr' is neither a string nor a list");
  NpyType nt;
  if (!npy_type(descr->s, &nt)) return false;

  const std::size_t es = dtype_size(nt.dtype);
  const auto need = static_cast<std::int64_t>(checked_bytes(dims, es, where));
  const std::size_t data_off = pre + static_cast<std::size_t>(hlen);
  const std::uint64_t have = m.size() - data_off;
  if (have < static_cast<std::uint64_t>(need))
    throw Error(where + ": data holds " + std::to_string(have) + " bytes, shape " + shape_str(dims) + " of " +
                detail::quote(descr->s) + " needs " + std::to_string(need));

  RawTensor t;
  t.dtype = nt.dtype;
  t.shape = dims;
  t.bytes.resize(static_cast<std::size_t>(need));
  const std::uint8_t* src = m.data() + data_off;
  if (fortran->i && dims.size() > 1) {
    std::vector<std::int64_t> strides(dims.size());
    std::int64_t s = 1;
    for (std::size_t k = 0; k < dims.size(); ++k) {
      strides[k] = s;
      s *= dims[k];
    }
    detail::strided_copy(src, es, 0, dims, strides, t.bytes.data());
  } else if (need) {
    std::memcpy(t.bytes.data(), src, static_cast<std::size_t>(need));
  }
  if (nt.big_endian)
    for (std::size_t k = 0; k < t.bytes.size(); k += es) std::reverse(t.bytes.begin() + k, t.bytes.begin() + k + es);
  *out = std::move(t);
  return true;
}

std::vector<std::uint8_t> encode_npy(const std::string& key, const RawTensor& t) {
  const char* descr = npy_descr(t.dtype);
  if (!descr) throw Error("write_npz: " + detail::quote(key) + ": " + dtype_name(t.dtype) + " has no NumPy dtype");
  std::int64_t numel = 0, need = 0;
  if (!detail::checked_numel(t.shape, &numel) ||
      !detail::mul_ok(numel, static_cast<std::int64_t>(dtype_size(t.dtype)), &need) ||
      static_cast<std::uint64_t>(need) != t.bytes.size())
    throw Error("write_npz: " + detail::quote(key) + ": holds " + std::to_string(t.bytes.size()) + " bytes, shape " +
                shape_str(t.shape) + " of " + dtype_name(t.dtype) + " needs " + std::to_string(need));
  std::string shape = "(";
  for (std::size_t k = 0; k < t.shape.size(); ++k) {
    if (k) shape += ", ";
    shape += std::to_string(t.shape[k]);
  }
  if (t.shape.size() == 1) shape += ",";
  shape += ")";
  std::string header = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  std::size_t pre = 10;
  std::size_t total = pre + header.size() + 1;
  if ((total + 63) / 64 * 64 - pre > 65535) pre = 12;  // version 2.0: 4-byte header length
  total = pre + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  const std::size_t hlen = header.size();
  std::vector<std::uint8_t> out;
  out.reserve(pre + hlen + t.bytes.size());
  const std::uint8_t magic[8] = {0x93, 'N', 'U', 'M', 'P', 'Y', static_cast<std::uint8_t>(pre == 10 ? 1 : 2), 0};
  out.insert(out.end(), magic, magic + 8);
  out.push_back(static_cast<std::uint8_t>(hlen & 0xff));
  out.push_back(static_cast<std::uint8_t>((hlen >> 8) & 0xff));
  if (pre == 12) {
    out.push_back(static_cast<std::uint8_t>((hlen >> 16) & 0xff));
    out.push_back(static_cast<std::uint8_t>((hlen >> 24) & 0xff));
  }
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), t.bytes.begin(), t.bytes.end());
  return out;
}

}  // namespace

TensorMap read_npz(const std::uint8_t* data, std::size_t size, const std::string& name,
                   std::vector<std::string>* skipped, const ReadLimits& limits) {
  ZipReader zip(data, size, name);
  detail::Budget budget(limits.max_bytes);
  TensorMap out;
  for (std::size_t i = 0; i < zip.size(); ++i) {
    const std::string& entry = zip.entry_name(i);
    if (!entry.empty() && entry.back() == '/') continue;  // directory
    std::string key = entry;
    if (key.size() > 4 && key.compare(key.size() - 4, 4, ".npy") == 0) key.resize(key.size() - 4);
    if (!limits.only.empty() && std::find(limits.only.begin(), limits.only.end(), key) == limits.only.end()) {
      if (skipped) skipped->push_back(key);  // listed, never decompressed
      continue;
    }
    const std::string where = name + ": " + detail::quote(key);
    RawTensor t;
    bool held = false;
    try {
      held = read_npy(zip.read(i, &budget), where, &t);
    } catch (const std::bad_alloc&) {
      budget.out_of_memory(name);
    }
    if (!held) {
      if (skipped) skipped->push_back(key);
      continue;
    }
    if (!out.emplace(key, std::move(t)).second) throw Error(where + ": present twice in the archive");
  }
  return out;
}

TensorMap read_npz(const std::string& path, std::vector<std::string>* skipped, const ReadLimits& limits) {
  const std::vector<std::uint8_t> data = read_file(path);
  return read_npz(data.data(), data.size(), path, skipped, limits);
}

std::vector<std::uint8_t> write_npz_bytes(const TensorMap& arrays) {
  std::vector<ZipMember> members;
  members.reserve(arrays.size());
  for (const auto& [key, t] : arrays) members.push_back({key + ".npy", encode_npy(key, t)});
  return build_zip(members);
}

void write_npz(const std::string& path, const TensorMap& arrays) {
  std::vector<std::uint8_t> bytes;
  try {
    bytes = write_npz_bytes(arrays);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw Error(path + ": cannot open for writing: " + std::strerror(errno));
  const std::size_t n = std::fwrite(bytes.data(), 1, bytes.size(), f);
  const int e1 = n == bytes.size() ? 0 : errno;
  const int rc = std::fclose(f);
  if (n != bytes.size() || rc != 0)
    throw Error(path + ": cannot write: " + std::strerror(e1 ? e1 : errno));
}

}  // namespace dfp::io
