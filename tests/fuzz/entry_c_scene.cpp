// The c_scene fuzz entry point: the input is a small program of C API calls
// on a scene (include/dfp/dfp.h) — dfp_scene_new / _new_for_model, dfp_scene_set
// of the model's keys or other names with shapes and values taken from the
// input (the expected shape or not, NaN and huge values, negative or
// overflowing dimensions), dfp_encode, dfp_plan with sampler parameters from
// the input — against a tiny DFP and a tiny DP model.
//
// Bugs it reports (std::logic_error, which the fuzz target does not catch):
// a call failing with a message that is no dfp::Error of the library's own
// (std::bad_alloc, an unknown exception), and a plan that returns a point
// that is not finite (a silent wrong plan). Crashes and sanitizer reports
// speak for themselves.
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "model/format.h"
#include <dfp/dfp.h>
#include <dfp/scene.h>
#include "tests/fuzz/entry_points.h"

namespace dfp::fuzz {

namespace {

struct Input {
  const std::uint8_t* p;
  std::size_t n;
  bool empty() const { return n == 0; }
  std::uint8_t u8() {
    if (!n) return 0;
    --n;
    return *p++;
  }
  std::uint32_t u32() { return u8() | std::uint32_t(u8()) << 8 | std::uint32_t(u8()) << 16 | std::uint32_t(u8()) << 24; }
  float f32() {
    const std::uint32_t b = u32();
    float f;
    std::memcpy(&f, &b, 4);
    return f;
  }
};

struct Model {
  dfp_model* m = nullptr;
  dfp_planner* p = nullptr;
  Config c;
  Scene worst;
};

Model make(Arch arch) {
  Config c = scene_config(arch);
  c.hidden_dim = 16, c.num_heads = 2, c.encoder_depth = 1, c.decoder_depth = 1, c.future_len = 4;
  c.history_len = 2, c.chunk_len = 2, c.chunk_stride = 2, c.sampler.steps = 2;
  c.predicted_neighbor_num = arch == Arch::dp ? 1 : 0;
  set_default_normalizers(c);
  const auto bytes = build_model_file(c, random_weights(c, 7), "fuzz c_scene");
  char err[256];
  Model r;
  r.c = c;
  r.m = dfp_model_load_bytes(bytes.data(), bytes.size(), "c_scene.dfp", err, sizeof err);
  if (!r.m) throw std::logic_error(std::string("c_scene: tiny model: ") + err);
  dfp_planner_params pp = dfp_planner_default_params();
  pp.threads = 1;
  pp.pin = 0;
  r.p = dfp_planner_new(r.m, pp, err, sizeof err);
  if (!r.p) throw std::logic_error(std::string("c_scene: planner: ") + err);
  r.worst = Scene::worst_case(c, 5);
  return r;
}

// A failed call must carry one of the library's own errors.
void check_failure(const char* call) {
  const std::string e = dfp_last_error();
  set_last_error(e);
  if (e.empty() || e == "std::bad_alloc" || e == "unknown error" || e.rfind("vector", 0) == 0 ||
      e.find("basic_string") != std::string::npos)
    throw std::logic_error(std::string("c_scene: ") + call + " failed without a dfp::Error: '" + e + "'");
}

constexpr std::size_t kMaxValues = 1 << 16;  // what the input may back with data

}  // namespace

bool c_scene(const std::uint8_t* data, std::size_t size) {
  static Model models[2] = {make(Arch::dfp), make(Arch::dp)};
  set_last_error("");
  Input in{data, size};
  const std::uint8_t head = in.u8();
  Model& md = models[head & 1];
  std::unique_ptr<dfp_scene, void (*)(dfp_scene*)> scene((head & 2) ? dfp_scene_new() : dfp_scene_new_for_model(md.m, nullptr, 0),
                                                       dfp_scene_free);
  if (!scene) throw std::logic_error("c_scene: no scene");
  const int nkeys = dfp_scene_key_count(md.m);
  std::vector<float> values;
  bool planned = false;
  for (int ops = 0; ops < 48 && !in.empty(); ++ops) {
    const std::uint8_t op = in.u8();
    if (op % 8 < 6) {  // dfp_scene_set
      std::string key;
      const std::uint8_t k = in.u8();
      if (k < 0xf0) {
        key = dfp_scene_key(md.m, k % nkeys);
      } else {
        for (int i = in.u8() % 12; i > 0; --i) key += char(in.u8());
      }
      std::int64_t shape[10] = {};
      int ndim = 0;
      const SceneArray* base = md.worst.find(key);
      if (base && (op & 0x40) == 0) {  // the expected shape
        ndim = int(base->shape.size());
        for (int i = 0; i < ndim; ++i) shape[i] = base->shape[std::size_t(i)];
      } else {
        ndim = in.u8() % 10;  // the API takes 0 .. 8
        for (int i = 0; i < ndim; ++i) {
          const std::uint8_t d = in.u8();
          shape[i] = d == 0xff ? INT64_MAX : d == 0xfe ? -1 : d == 0xfd ? (std::int64_t(1) << 40) : d % 40;
        }
      }
      // The call reads product(shape) values: give them when the input can
      // back them; a shape the API must refuse before reading (rank over 8,
      // a negative extent, a byte size past SIZE_MAX) goes in without data.
      unsigned __int128 product = 1;
      bool refused = ndim > 8;
      for (int i = 0; i < ndim && !refused; ++i) {
        refused = shape[i] < 0;
        product *= shape[i] < 0 ? 1u : static_cast<unsigned __int128>(shape[i]);
        refused = refused || product * 4 > static_cast<unsigned __int128>(SIZE_MAX);
      }
      if (!refused && product > kMaxValues) continue;
      const std::size_t count = refused ? 0 : std::size_t(product);
      values.assign(count, 0.0f);
      if (base && base->data.size() == count) values = base->data;
      for (int i = in.u8() % 8; i > 0 && count; --i) {
        const std::size_t at = in.u32() % count;
        values[at] = (op & 0x80) ? in.f32() : values[at] + float(std::int8_t(in.u8())) * 0.25f;
      }
      // The API refuses a NULL data pointer (also for no values): an empty or
      // refused shape gets a pointer to nothing it may read.
      static float nothing = 0.0f;
      if (dfp_scene_set(scene.get(), key.c_str(), values.empty() ? &nothing : values.data(), shape, ndim, nullptr, 0) != 0)
        check_failure("dfp_scene_set");
    } else {  // dfp_encode, or dfp_plan with the input's sampler parameters
      dfp_plan_params pp = dfp_plan_default_params(md.m);
      if (op & 0x10) pp.cfg_weight = in.f32();
      if (op & 0x20) pp.history_anneal_beta = in.f32();
      if (op & 0x40) pp.init_noise_std = in.f32();
      if (op & 0x80) pp.steps = int(in.u8() % 24) - 2;
      pp.seed = in.u32();
      dfp_point pts[64];
      if (op % 8 == 6) {
        if (dfp_encode(md.p, scene.get(), nullptr, 0) != 0) check_failure("dfp_encode");
      } else {
        const int n = dfp_plan(md.p, scene.get(), &pp, pts, 64, nullptr, 0);
        if (n < 0) {
          check_failure("dfp_plan");
        } else {
          planned = true;
          for (int i = 0; i < n; ++i)
            if (!std::isfinite(pts[i].x) || !std::isfinite(pts[i].y) || !std::isfinite(pts[i].heading))
              throw std::logic_error("c_scene: dfp_plan returned a point that is not finite");
        }
      }
    }
  }
  return planned;
}

}  // namespace dfp::fuzz
