// Helpers of the model/io tests: hand-built pickles, small archives.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "model/io/readers.h"
#include "model/io/zip_archive.h"

namespace dfp::io::test {

inline std::string data_path(const std::string& rel) { return std::string(DFP_TEST_DATA) + "/" + rel; }

inline std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

// Emits pickle opcodes (protocol 2, as torch.save writes them).
struct Pickle {
  std::vector<std::uint8_t> b;

  Pickle& op(std::uint8_t c) { b.push_back(c); return *this; }
  Pickle& raw(const std::string& s) { b.insert(b.end(), s.begin(), s.end()); return *this; }
  Pickle& u32(std::uint32_t v) {
    for (int k = 0; k < 4; ++k) b.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
    return *this;
  }
  Pickle& proto() { return op(0x80).op(2); }
  Pickle& stop() { return op('.'); }
  Pickle& mark() { return op('('); }
  Pickle& empty_dict() { return op('}'); }
  Pickle& empty_list() { return op(']'); }
  Pickle& empty_tuple() { return op(')'); }
  Pickle& none() { return op('N'); }
  Pickle& boolean(bool v) { return op(v ? 0x88 : 0x89); }
  Pickle& str(const std::string& s) { return op('X').u32(static_cast<std::uint32_t>(s.size())).raw(s); }
  Pickle& short_str(const std::string& s) { return op(0x8c).op(static_cast<std::uint8_t>(s.size())).raw(s); }
  Pickle& integer(std::int64_t v) {
    if (v >= 0 && v < 256) return op('K').op(static_cast<std::uint8_t>(v));
    if (v >= 0 && v < 65536) return op('M').op(static_cast<std::uint8_t>(v)).op(static_cast<std::uint8_t>(v >> 8));
    if (v >= INT32_MIN && v <= INT32_MAX) return op('J').u32(static_cast<std::uint32_t>(v));
    op(0x8a).op(8);  // LONG1 of 8 bytes
    for (int k = 0; k < 8; ++k) b.push_back(static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * k)));
    return *this;
  }
  Pickle& real(double d) {
    std::uint64_t u;
    std::memcpy(&u, &d, 8);
    op('G');
    for (int k = 7; k >= 0; --k) b.push_back(static_cast<std::uint8_t>(u >> (8 * k)));
    return *this;
  }
  Pickle& global(const std::string& module, const std::string& name) { return op('c').raw(module + "\n" + name + "\n"); }
  Pickle& tuple() { return op('t'); }
  Pickle& tuple1() { return op(0x85); }
  Pickle& tuple2() { return op(0x86); }
  Pickle& tuple3() { return op(0x87); }
  Pickle& reduce() { return op('R'); }
  Pickle& setitem() { return op('s'); }
  Pickle& setitems() { return op('u'); }
  Pickle& append() { return op('a'); }
  Pickle& appends() { return op('e'); }
  Pickle& build() { return op('b'); }
  Pickle& binpersid() { return op('Q'); }
  Pickle& put(std::uint8_t i) { return op('q').op(i); }
  Pickle& get(std::uint8_t i) { return op('h').op(i); }
  Pickle& long_put(std::uint32_t i) { return op('r').u32(i); }
  Pickle& long_get(std::uint32_t i) { return op('j').u32(i); }
  Pickle& ints(const std::vector<std::int64_t>& v) {
    mark();
    for (std::int64_t x : v) integer(x);
    return tuple();
  }
  Pickle& ordered_dict() { return global("collections", "OrderedDict").empty_tuple().reduce(); }

  // _rebuild_tensor_v2(persistent_load(('storage', torch.<type>, key, 'cpu', numel)),
  //                    offset, size, stride, False, OrderedDict())
  Pickle& tensor(const std::string& key, std::int64_t numel, std::int64_t offset,
                 const std::vector<std::int64_t>& size, const std::vector<std::int64_t>& stride,
                 const std::string& type = "FloatStorage") {
    global("torch._utils", "_rebuild_tensor_v2");
    mark();
    mark().str("storage").global("torch", type).str(key).str("cpu").integer(numel).tuple();
    binpersid();
    integer(offset).ints(size).ints(stride).boolean(false).ordered_dict();
    tuple();
    return reduce();
  }
};

// A torch.save-like zip: archive/data.pkl, archive/data/<key>..., archive/version.
inline std::vector<std::uint8_t> pth_zip(const Pickle& p, const std::vector<ZipMember>& storages = {},
                                         const std::string& root = "archive") {
  std::vector<ZipMember> m;
  m.push_back({root + "/data.pkl", p.b});
  for (const ZipMember& s : storages) m.push_back({root + "/data/" + s.name, s.data});
  m.push_back({root + "/version", bytes_of("3\n")});
  return build_zip(m);
}

template <typename T>
std::vector<std::uint8_t> raw_bytes(const std::vector<T>& v) {
  std::vector<std::uint8_t> out(v.size() * sizeof(T));
  std::memcpy(out.data(), v.data(), out.size());
  return out;
}

template <typename T>
std::vector<T> values_of(const RawTensor& t) {
  std::vector<T> out(t.bytes.size() / sizeof(T));
  std::memcpy(out.data(), t.bytes.data(), t.bytes.size());
  return out;
}

// The message of the dfp::Error `f` throws ("" if it throws none).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const dfp::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace dfp::io::test
