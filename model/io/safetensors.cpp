// safetensors: u64 little-endian header length N, N bytes of JSON
// {name: {dtype, shape, data_offsets: [begin, end]}, "__metadata__": {...}},
// then the data; offsets are relative to the start of the data.
#include <algorithm>
#include <new>

#include <nlohmann/json.hpp>

#include "model/io/detail.h"
#include "model/io/json.h"
#include "model/io/readers.h"

namespace dfp::io {

namespace {

struct SafeDType {
  const char* name;
  DType dtype;
};

constexpr SafeDType kDTypes[] = {
    {"F32", DType::f32}, {"F64", DType::f64}, {"F16", DType::f16}, {"BF16", DType::bf16},
    {"I64", DType::i64}, {"I32", DType::i32}, {"I16", DType::i16}, {"I8", DType::i8},
    {"U8", DType::u8},   {"BOOL", DType::boolean},
};

struct Entry {
  std::string key;
  DType dtype;
  std::vector<std::int64_t> shape;
  std::uint64_t begin, end;
};

}  // namespace

TensorMap read_safetensors(const std::uint8_t* data, std::size_t size, const std::string& name,
                           const ReadLimits& limits) {
  using nlohmann::json;
  if (size < 8)
    throw Error(name + ": file size " + std::to_string(size) + " is smaller than the 8-byte header length");
  std::uint64_t hlen = 0;
  for (int k = 0; k < 8; ++k) hlen |= static_cast<std::uint64_t>(data[k]) << (8 * k);
  if (hlen > size - 8)
    throw Error(name + ": header length " + std::to_string(hlen) + " exceeds file size " + std::to_string(size));
  const std::uint8_t* hbeg = data + 8;
  const std::uint8_t* hend = hbeg + hlen;
  const std::uint64_t data_size = size - 8 - hlen;
  const std::uint8_t* body = hend;

  json header;
  try {
    // A header nests 3 deep. Without a bound, a deep one ("shape": [[[[...)
    // overflows the stack when an error message dumps it. A tensor named
    // twice is an error, not the last one silently.
    header = parse_json(reinterpret_cast<const char*>(hbeg), reinterpret_cast<const char*>(hend), name, "header", 64);
  } catch (const json::exception& e) {
    throw Error(name + ": header is not valid JSON: " + e.what());
  }
  if (!header.is_object()) throw Error(name + ": header is a JSON " + header.type_name() + ", expected an object");

  std::vector<Entry> entries;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& key = it.key();
    if (key == "__metadata__") continue;
    const std::string tn = name + ": tensor " + detail::quote(key);
    const json& v = it.value();
    if (!v.is_object()) throw Error(tn + ": header entry is a JSON " + std::string(v.type_name()) + ", expected an object");
    auto field = [&](const char* f) -> const json& {
      auto fit = v.find(f);
      if (fit == v.end()) throw Error(tn + ": header entry has no '" + f + "'");
      return *fit;
    };
    const json& jd = field("dtype");
    const json& js = field("shape");
    const json& jo = field("data_offsets");
    if (!jd.is_string()) throw Error(tn + ": dtype is a JSON " + std::string(jd.type_name()) + ", expected a string");
    const std::string ds = jd.get<std::string>();
    const SafeDType* found = nullptr;
    for (const SafeDType& sd : kDTypes)
      if (ds == sd.name) found = &sd;
    if (!found)
      throw Error(tn + ": unknown dtype " + detail::quote(ds) + " (supported: F32, F64, F16, BF16, I64, I32, I16, I8, U8, BOOL)");
    Entry e;
    e.key = key;
    e.dtype = found->dtype;
    if (!js.is_array()) throw Error(tn + ": shape is a JSON " + std::string(js.type_name()) + ", expected an array");
    for (const json& d : js) {
      if (!d.is_number_unsigned() || d.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX))
        throw Error(tn + ": shape " + js.dump() + " is not an array of non-negative integers");
      e.shape.push_back(d.get<std::int64_t>());
    }
    if (!jo.is_array() || jo.size() != 2 || !jo[0].is_number_unsigned() || !jo[1].is_number_unsigned())
      throw Error(tn + ": data_offsets " + jo.dump() + " is not [begin, end]");
    e.begin = jo[0].get<std::uint64_t>();
    e.end = jo[1].get<std::uint64_t>();
    const std::string offs = "data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) + "]";
    if (e.begin > e.end) throw Error(tn + ": " + offs + " out of order (begin > end)");
    if (e.end > data_size)
      throw Error(tn + ": " + offs + " exceed the data size " + std::to_string(data_size) + " (file size " +
                  std::to_string(size) + ", header length " + std::to_string(hlen) + ")");
    const std::uint64_t bytes = checked_bytes(e.shape, dtype_size(e.dtype), tn);
    if (bytes != e.end - e.begin)
      throw Error(tn + ": " + offs + " span " + std::to_string(e.end - e.begin) + " bytes, expected " +
                  std::to_string(bytes) + " (shape " + shape_str(e.shape) + " x " + ds + ")");
    entries.push_back(std::move(e));
  }

  std::vector<const Entry*> order;
  for (const Entry& e : entries) order.push_back(&e);
  std::sort(order.begin(), order.end(), [](const Entry* a, const Entry* b) {
    return a->begin != b->begin ? a->begin < b->begin : a->end < b->end;
  });
  const Entry* prev = nullptr;  // the non-empty tensor reaching furthest so far
  for (const Entry* cur : order) {
    if (cur->end == cur->begin) continue;
    if (prev && cur->begin < prev->end) {
      const Entry& a = *prev;
      const Entry& b = *cur;
      throw Error(name + ": tensors " + detail::quote(a.key) + " (data_offsets [" + std::to_string(a.begin) + ", " +
                  std::to_string(a.end) + "]) and " + detail::quote(b.key) + " (data_offsets [" +
                  std::to_string(b.begin) + ", " + std::to_string(b.end) + "]) overlap");
    }
    if (!prev || cur->end > prev->end) prev = cur;
  }

  TensorMap out;
  detail::Budget budget(limits.max_bytes);
  for (const Entry& e : entries) {
    budget.take(e.end - e.begin, name + ": tensor " + detail::quote(e.key));
    RawTensor t;
    t.dtype = e.dtype;
    t.shape = e.shape;
    try {
      t.bytes.assign(body + e.begin, body + e.end);
    } catch (const std::bad_alloc&) {
      budget.out_of_memory(name);
    }
    const std::string key = detail::strip_module(e.key);
    if (!out.emplace(key, std::move(t)).second)
      throw Error(name + ": tensor " + detail::quote(key) + " present twice (with and without 'module.')");
  }
  return out;
}

TensorMap read_safetensors(const std::string& path, const ReadLimits& limits) {
  const std::vector<std::uint8_t> data = read_file(path);
  return read_safetensors(data.data(), data.size(), path, limits);
}

}  // namespace dfp::io
