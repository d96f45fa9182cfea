#include "tests/fuzz/entry_points.h"

#include <string>

#include "model/fp_config.h"
#include <dfp/error.h>
#include "model/io/readers.h"
#include "model/model_file.h"
#include "runtime/core/input_checks.h"
#include <dfp/scene.h>

namespace dfp::fuzz {

namespace {

// Reads every value, so that a reader returning a view past its buffer or a
// tensor whose bytes do not match its shape is caught (by ASan, or here).
void touch(const io::TensorMap& m) {
  for (const auto& [key, t] : m) {
    const std::vector<float> v = t.to_f32();
    if (std::int64_t(v.size()) != t.numel())
      throw std::logic_error(key + ": " + std::to_string(v.size()) + " values for shape " + io::shape_str(t.shape));
  }
}


template <class F>
bool accepted(F&& f) {
  set_last_error("");
  try {
    f();
    return true;
  } catch (const Error& e) {
    set_last_error(e.what());
    return false;
  }
}

// The readers' budget here: the targets' inputs are at most 256 KiB, and a
// memory bomb must fail against it long before the fuzzer's RSS limit.
io::ReadLimits fuzz_limits() {
  io::ReadLimits l;
  l.max_bytes = kReadBudget;
  return l;
}

}  // namespace

namespace {
std::string& last_error_slot() {
  thread_local std::string s;
  return s;
}
}  // namespace

const std::string& last_error() { return last_error_slot(); }
void set_last_error(const std::string& e) { last_error_slot() = e; }

bool model_file(const std::uint8_t* data, std::size_t size) {
  return accepted([&] {
    auto f = ModelFile::from_bytes(data, size, "fuzz.dfp");
    // First and last value of every tensor: the loader's bounds checks hold.
    volatile float sink = 0;
    for (const auto& t : f->tensors())
      if (t.bytes >= 2) {
        const auto* p = static_cast<const volatile std::uint8_t*>(t.raw());
        sink = sink + float(p[0]) + float(p[t.bytes - 1]);
      }
    (void)sink;
  });
}

bool pth(const std::uint8_t* data, std::size_t size) {
  return accepted([&] { touch(io::read_pth(data, size, "fuzz.pth", fuzz_limits())); });
}

bool safetensors(const std::uint8_t* data, std::size_t size) {
  return accepted([&] { touch(io::read_safetensors(data, size, "fuzz.safetensors", fuzz_limits())); });
}

bool args_json(const std::uint8_t* data, std::size_t size) {
  return accepted([&] {
    const Config c = parse_args_json(std::string(reinterpret_cast<const char*>(data), size), "args.json");
    (void)c.signature();
  });
}

bool fp_config(const std::uint8_t* data, std::size_t size) {
  return accepted([&] {
    const Config c = parse_fp_config(std::string(reinterpret_cast<const char*>(data), size), "config.yaml");
    (void)c.signature();
  });
}

Config scene_config(Arch arch) {
  Config c;
  c.arch = arch;
  c.agent_num = 3, c.time_len = 3, c.static_objects_num = 2;
  c.lane_num = 3, c.lane_len = 2, c.route_num = 2, c.route_len = 2;
  return c;
}

bool npz_scene(const std::uint8_t* data, std::size_t size) {
  io::TensorMap m;
  // As Scene::from_npz reads a file: the DFP keys (DP's are a subset) only.
  std::vector<std::string> skipped;
  if (!accepted([&] { m = io::read_npz(data, size, "fuzz.npz", &skipped, scene_read_limits(scene_config(Arch::dfp))); }))
    return false;
  bool any = false;
  for (Arch arch : {Arch::dfp, Arch::dp}) {
    any = accepted([&] {
      // As Scene::from_npz does, from memory.
      const Config c = scene_config(arch);
      Scene s;
      for (const auto& k : observation_keys(c.arch)) {
        auto it = m.find(k.key);
        if (it == m.end()) throw Error(std::string("fuzz.npz: missing key '") + k.key + "'");
        s.set(k.key, it->second.to_f32(), it->second.shape);
      }
      s.validate(c);
    }) || any;
  }
  return any;
}

}  // namespace dfp::fuzz
