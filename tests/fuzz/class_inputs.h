// One input of each class of hostile input the second reliability review
// found (issue 13; docs/reliability.md), built in code: dfp-fuzz-seeds writes
// them into the seed corpus (tests/fuzz/corpus/<target>/), so the fuzzers
// start next to every class, and tests/reliability/test_class_inputs.cpp
// checks that each gets its exact error through the fuzz entry point.
//
// The bombs are small: a deflated member or a repeated opcode asks for far
// more than the input holds (the targets' read budget is kReadBudget).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "model/format.h"
#include "model/io/zip_archive.h"
#include <dfp/scene.h>
#include "schema/dfp_model_generated.h"
#include "tests/fuzz/entry_points.h"
#include "tests/io/io_test_util.h"

namespace dfp::fuzz {

struct ClassInput {
  const char* target;  // kTargets[].name
  std::string file;    // its name in the corpus
  std::vector<std::uint8_t> bytes;
  std::string error;   // the exact dfp::Error; "" if the target accepts it
  bool prefix = false;  // `error` is the message's beginning
};

namespace class_detail {

using io::ZipMember;
using io::test::Pickle;

inline std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

// A float as the errors print it (model/values.cpp: %.9g).
inline std::string g9(float v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", double(v));
  return b;
}

// A torch.save zip of one f32 tensor 'w' whose storage is `storage_numel`
// floats held in a member of `member_bytes` zeros (deflated when asked).
inline std::vector<std::uint8_t> one_tensor_pth(std::int64_t storage_numel, const std::vector<std::int64_t>& size,
                                                const std::vector<std::int64_t>& stride, std::size_t member_bytes,
                                                bool deflate) {
  Pickle p;
  p.proto().empty_dict().mark();
  p.str("w").tensor("0", storage_numel, 0, size, stride);
  p.setitems().stop();
  std::vector<ZipMember> m = {{"archive/data.pkl", p.b},
                              {"archive/data/0", std::vector<std::uint8_t>(member_bytes, 0)},
                              {"archive/version", bytes_of("3\n")}};
  return io::build_zip(m, deflate);
}

inline std::vector<ClassInput> pth_inputs() {
  std::vector<ClassInput> v;
  // A stride-0 view of a 1-element storage whose shape's byte size wraps
  // 64 bits (the reader resized to the wrapped size and overran: SIGSEGV).
  v.push_back({"pth", "stride0_view_bytes_overflow.pth", one_tensor_pth(1, {1ll << 31, 1ll << 31}, {0, 0}, 4, false),
               "fuzz.pth: tensor 'w': shape [2147483648, 2147483648] x 4 bytes overflows"});
  v.push_back({"pth", "stride0_view_numel_2p62.pth", one_tensor_pth(1, {(1ll << 62) + 1}, {0}, 4, false),
               "fuzz.pth: tensor 'w': shape [4611686018427387905] x 4 bytes overflows"});
  // ... and one that fits 64 bits but would materialise 4 TiB.
  v.push_back({"pth", "stride0_view_4TiB.pth", one_tensor_pth(1, {1ll << 40}, {0}, 4, false),
               "fuzz.pth: tensor 'w': 4398046511104 bytes would exceed the read budget of 16777216 bytes", true});
  // A deflated storage of 32 MiB zeros (32 KB in the file).
  v.push_back({"pth", "deflated_storage_32MiB.pth", one_tensor_pth(8 << 20, {8 << 20}, {1}, 32 << 20, true),
               "fuzz.pth: zip entry 'archive/data/0': 33554432 bytes would exceed the read budget of 16777216 bytes",
               true});
  // A storage member far larger than its declared size: refused before it is inflated.
  v.push_back({"pth", "storage_larger_than_declared.pth", one_tensor_pth(1, {1}, {1}, 8 << 20, true),
               "fuzz.pth: tensor 'w': storage 'archive/data/0' holds 8388608 bytes, expected 4 (1 x f32)"});
  {  // SETITEM of one long key (memoised) into ever new dicts: every dict copies the key.
    Pickle p;
    p.proto().str(std::string(30000, 'k')).put(0);
    for (int i = 0; i < 4000; ++i) p.empty_dict().get(0).none().setitem();
    p.stop();
    v.push_back({"pth", "setitem_key_copies.pth",
                 io::build_zip({{"archive/data.pkl", p.b}, {"archive/version", bytes_of("3\n")}}, true),
                 "fuzz.pth: data.pkl: the pickle's values need more than ", true});
  }
  {  // APPEND of one memoised value, 100000 times: the list grows by the input only.
    Pickle p;
    p.proto().empty_dict().str("x").empty_list().none().put(0).append();
    for (int i = 0; i < 100000; ++i) p.get(0).append();
    p.setitem().stop();
    v.push_back({"pth", "append_growth.pth",
                 io::build_zip({{"archive/data.pkl", p.b}, {"archive/version", bytes_of("3\n")}}, true),
                 "fuzz.pth: data.pkl: the state dict (top-level dict) holds no tensors"});
  }
  {  // Issue 24: one memoised long key given to 4096 persistent ids (each
     // storage copied it: 4096 x the key); storages share it now.
    Pickle p;
    p.proto().str(std::string(30000, 'k')).put(0).global("torch", "FloatStorage").put(1).mark();
    for (int i = 0; i < 4096; ++i) p.mark().str("storage").get(1).get(0).str("cpu").integer(0).tuple().binpersid();
    p.tuple().stop();
    v.push_back({"pth", "persid_key_copies.pth",
                 io::build_zip({{"archive/data.pkl", p.b}, {"archive/version", bytes_of("3\n")}}, true),
                 "fuzz.pth: data.pkl: top-level object is a tuple, expected a dict"});
  }
  {  // Issue 24: SETITEM of one memoised long key into one dict, 100000
     // times: no memory, but the key hashed each time (the work budget).
    Pickle p;
    p.proto().empty_dict().str(std::string(30000, 'k')).put(0).none().setitem();
    for (int i = 1; i < 100000; ++i) p.get(0).none().setitem();
    p.stop();
    v.push_back({"pth", "setitem_same_key_work.pth",
                 io::build_zip({{"archive/data.pkl", p.b}, {"archive/version", bytes_of("3\n")}}, true),
                 "fuzz.pth: data.pkl: SETITEM: hashing a dict key of 30000 bytes would exceed the pickle's work "
                 "budget of ",
                 true});
  }
  return v;
}

inline std::vector<std::uint8_t> safetensors_file(const std::string& header, const std::vector<std::uint8_t>& data) {
  std::vector<std::uint8_t> out;
  out.reserve(8 + header.size() + data.size());
  for (int k = 0; k < 8; ++k) out.push_back(std::uint8_t(std::uint64_t(header.size()) >> (8 * k)));
  for (char ch : header) out.push_back(std::uint8_t(ch));
  for (std::uint8_t b : data) out.push_back(b);
  return out;
}

inline std::vector<ClassInput> safetensors_inputs() {
  std::vector<ClassInput> v;
  v.push_back({"safetensors", "duplicate_key.safetensors",
               safetensors_file(R"({"w":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
                                R"("w":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                                std::vector<std::uint8_t>(8, 0)),
               "fuzz.safetensors: key 'w' appears twice"});
  {  // 1000 entries: a header of many objects (a parser callback made this quadratic).
    std::string h = "{";
    for (int i = 0; i < 1000; ++i)
      h += std::string(i ? "," : "") + "\"t" + std::to_string(i) + R"(":{"dtype":"F32","shape":[0],"data_offsets":[0,0]})";
    v.push_back({"safetensors", "valid_many_entries.safetensors", safetensors_file(h + "}", {}), ""});
  }
  // NaN, Inf and 3e38 in f32 and an f16 Inf: the reader returns them as they
  // are; dfp-export refuses them (test_class_inputs.cpp).
  const std::vector<float> bad = {1.0f, NAN, INFINITY, 3e38f};
  std::vector<std::uint8_t> d = io::test::raw_bytes(bad);
  d.push_back(0x00), d.push_back(0x7c);  // f16 +inf
  v.push_back({"safetensors", "valid_nonfinite_values.safetensors",
               safetensors_file(R"({"a":{"dtype":"F32","shape":[4],"data_offsets":[0,16]},)"
                                R"("h":{"dtype":"F16","shape":[1],"data_offsets":[16,18]}})",
                                d),
               ""});
  return v;
}

// A tiny DFP args.json with `set` applied; `raw` is spliced in as the
// object's first members (a key given twice).
inline std::string tiny_args(const nlohmann::json& set, const std::string& raw = "") {
  nlohmann::json j = {{"architecture", "dfp"}, {"hidden_dim", 16},  {"num_heads", 2},     {"encoder_depth", 1},
                      {"decoder_depth", 1},    {"agent_num", 2},    {"time_len", 3},      {"static_objects_num", 1},
                      {"lane_num", 2},         {"lane_len", 2},     {"route_num", 1},     {"route_len", 2},
                      {"future_len", 4},       {"history_len", 2},  {"chunk_len", 2},
                      {"state_normalizer", {{"mean", {10, 0, 0, 0}}, {"std", {20, 20, 1, 1}}}}};
  if (set.is_object()) j.update(set);
  return "{" + raw + j.dump().substr(1);
}

inline std::vector<ClassInput> args_inputs() {
  std::vector<ClassInput> v;
  v.push_back({"args_json", "duplicate_key.json", bytes_of(tiny_args({}, R"("hidden_dim":32,)")),
               "args.json: key 'hidden_dim' appears twice"});
  v.push_back({"args_json", "hidden_dim_65536.json", bytes_of(tiny_args({{"hidden_dim", 65536}})),
               "args.json: size hidden_dim = 65536: expected 1 .. 4096"});
  v.push_back({"args_json", "agents_65536_steps_65536.json",
               bytes_of(tiny_args({{"agent_num", 65536}, {"time_len", 65536}})),
               "args.json: size agent_num = 65536: expected 1 .. 1024"});
  v.push_back({"args_json", "agents_1024_steps_1024.json",
               bytes_of(tiny_args({{"agent_num", 1024}, {"time_len", 1024}})),
               "args.json: agent_num * time_len = 1048576: expected at most 65536 agent steps"});
  v.push_back({"args_json", "beta_minus_1e30.json", bytes_of(tiny_args({{"history_anneal_beta", -1e30}})),
               "args.json: sampler: history_anneal_beta = " + g9(float(-1e30)) + ": expected 0 .. 100"});
  v.push_back({"args_json", "std_1e-38.json",
               bytes_of(tiny_args({{"observation_normalizer", {{"lanes_speed_limit", {{"mean", {0}}, {"std", {1e-38}}}}}}})),
               "args.json: observation_normalizer.lanes_speed_limit.std value " + g9(float(1e-38)) +
                   " at flat index 0: expected 0.0001 .. 10000"});
  v.push_back({"args_json", "mean_3e38.json",
               bytes_of(tiny_args({{"observation_normalizer", {{"lanes_speed_limit", {{"mean", {3e38}}, {"std", {1}}}}}}})),
               "args.json: observation_normalizer.lanes_speed_limit.mean value " + g9(float(3e38)) +
                   " at flat index 0: expected |value| <= 10000"});
  {  // Many objects under a key the reader ignores (quadratic with a parser callback).
    nlohmann::json notes = nlohmann::json::object();
    for (int i = 0; i < 2000; ++i) notes[std::to_string(i).insert(0, 1, 'k')] = nlohmann::json::object();
    v.push_back({"args_json", "valid_many_objects.json", bytes_of(tiny_args({{"notes", notes}})), ""});
  }
  return v;
}

// The tiny sizes of the model-file seeds. A real tiny model is ~900 KB (the
// mixers' widths are fixed: 128 channels, 512 preproj hidden); with all-zero
// weights whose tensors of one byte size share one data vector
// (WriteOptions::share_data) the file is under 200 KB.
inline Config tiny_config(Arch arch) {
  Config c;
  c.arch = arch;
  c.hidden_dim = 16, c.num_heads = 2, c.encoder_depth = 1, c.decoder_depth = 1;
  c.agent_num = 2, c.time_len = 3, c.static_objects_num = 1;
  c.lane_num = 2, c.lane_len = 2, c.route_num = 1, c.route_len = 2;
  c.future_len = 4;
  if (arch == Arch::dfp) {
    c.history_len = 2, c.chunk_len = 2, c.chunk_stride = 2, c.predicted_neighbor_num = 0;
  } else {
    c.predicted_neighbor_num = 1;
    c.future_len = 1;  // DP tokens are (1 + future_len) x 4: keeps the seed under 200 KB
  }
  c.sampler.steps = 2;
  set_default_normalizers(c);
  c.validate();
  return c;
}

// The tiny model file, with `edit` applied to its zero weights before writing
// (the checksum is of the edited weights).
template <class Edit>
std::vector<std::uint8_t> tiny_model(Arch arch, Edit&& edit, const WriteOptions& o = {}) {
  const Config c = tiny_config(arch);
  Weights w;
  for (const auto& s : expected_tensors(c)) {
    std::size_t n = 1;
    for (auto d : s.shape) n *= std::size_t(d);
    w[s.name] = {s.shape, std::vector<float>(n, 0.0f)};
  }
  edit(w);
  WriteOptions opt = o;
  opt.share_data = true;
  return build_model_file(c, w, "dfp-fuzz-seeds (shared data)", nullptr, opt);
}

inline std::vector<ClassInput> model_inputs() {
  std::vector<ClassInput> v;
  // The first tensor holds data of its own (the later ones of its size share it).
  const std::string first = expected_tensors(tiny_config(Arch::dfp)).front().name;
  {  // One flipped byte inside a weight tensor (loaded and planned before).
    auto b = tiny_model(Arch::dfp, [](Weights&) {});
    auto* m = fb::GetMutableModel(b.data());
    m->mutable_tensors()->GetMutableObject(0)->mutable_data()->Mutate(0, 0x5a);
    v.push_back({"model_file", "flipped_weight_byte.dfp.bin", b,
                 "fuzz.dfp: weights checksum mismatch: the file records 0x", true});
  }
  for (const auto& bad : {std::pair<const char*, float>{"nan", NAN}, {"inf", INFINITY}, {"3e38", 3e38f}}) {
    const char* name = bad.first;
    const float value = bad.second;
    auto b = tiny_model(Arch::dfp, [&](Weights& w) { w.at(first).data[3] = value; });
    v.push_back({"model_file", std::string("weight_") + name + "_rehashed.dfp.bin", b,
                 "fuzz.dfp: tensor '" + first + "' value " +
                     (std::string(name) == "3e38" ? g9(value) + " at flat index 3: expected |value| <= 65504"
                                                  : std::string(name) + " at flat index 3 is not finite")});
  }
  {
    WriteOptions o;
    o.write_checksum = false;
    v.push_back({"model_file", "no_weights_checksum.dfp.bin", tiny_model(Arch::dfp, [](Weights&) {}, o),
                 "fuzz.dfp: no weights checksum (weights_xxh3): written by a dfp-export that did not checksum its "
                 "weights; export it again"});
  }
  {  // Sampler and normaliser values patched into a good file.
    auto b = tiny_model(Arch::dfp, [](Weights&) {});
    fb::GetMutableModel(b.data())->mutable_sampler()->mutate_history_anneal_beta(-1e30f);
    v.push_back({"model_file", "beta_minus_1e30.dfp.bin", b,
                 "fuzz.dfp: sampler: history_anneal_beta = " + g9(-1e30f) + ": expected 0 .. 100"});
    b = tiny_model(Arch::dfp, [](Weights&) {});
    fb::GetMutableModel(b.data())->mutable_state_normalizer()->GetMutableObject(0)->mutable_std()->Mutate(1, 1e-38f);
    v.push_back({"model_file", "std_1e-38.dfp.bin", b,
                 "fuzz.dfp: state_normalizer[0].std value " + g9(1e-38f) + " at flat index 1: expected 0.0001 .. 10000"});
  }
  return v;
}

inline std::vector<ClassInput> npz_inputs() {
  std::vector<ClassInput> v;
  const Scene s = Scene::worst_case(scene_config(Arch::dfp), 3);
  std::vector<ZipMember> good;
  for (const auto& [key, a] : s.arrays()) {
    io::RawTensor t;
    t.shape = a.shape;
    t.bytes = io::test::raw_bytes(a.data);
    good.push_back({key + ".npy", io::write_npz_bytes({{"x", t}})});
  }
  // write_npz_bytes made a one-member zip per key: take the member back out.
  for (auto& m : good) {
    io::ZipReader z(m.data.data(), m.data.size(), "x");
    m.data = z.read(0);
  }
  {  // A 32 MiB deflated member (32 KB) that no model reads: listed, never decompressed.
    auto m = good;
    m.push_back({"extra_zeros.npy", std::vector<std::uint8_t>(32 << 20, 0)});
    v.push_back({"npz_scene", "valid_unused_member_bomb.npz", io::build_zip(m, true), ""});
  }
  {  // A key the model reads, deflated to 32 KB from 32 MiB.
    auto m = good;
    for (auto& x : m)
      if (x.name == "lanes.npy") x.data.resize(32 << 20, 0);
    v.push_back({"npz_scene", "deflated_member_32MiB.npz", io::build_zip(m, true),
                 "fuzz.npz: zip entry 'lanes.npy': 33554432 bytes would exceed the read budget of ", true});
  }
  {  // Two members of one name (libzip said only "File already exists"): a
     // copy of the first under a placeholder of the same length, renamed in
     // the local and central headers (the CRCs cover the data, not names).
    auto m = good;
    const std::string twin(m[0].name.size(), 'Z');
    m.push_back({twin, m[0].data});
    auto z = io::build_zip(m);
    for (auto it = z.begin(); (it = std::search(it, z.end(), twin.begin(), twin.end())) != z.end();)
      it = std::copy(m[0].name.begin(), m[0].name.end(), it);
    v.push_back({"npz_scene", "duplicate_member.npz", z,
                 "fuzz.npz: zip archive names the member '" + m[0].name + "' twice"});
  }
  return v;
}

// A c_scene program (entry_c_scene.cpp): every key of the model set with its
// expected shape and worst-case values, `edits` applied, then `tail` (plans).
inline std::vector<std::uint8_t> c_scene_program(Arch arch, const std::vector<std::uint8_t>& edits,
                                                  const std::vector<std::uint8_t>& tail) {
  std::vector<std::uint8_t> p = {std::uint8_t(arch == Arch::dp ? 1 : 0)};  // a sized scene
  const int keys = int(observation_keys(arch).size());
  for (int k = 0; k < keys; ++k) p.insert(p.end(), {0x00, std::uint8_t(k), 0x00});  // set, no edits
  p.insert(p.end(), edits.begin(), edits.end());
  p.insert(p.end(), tail.begin(), tail.end());
  return p;
}

inline std::vector<std::uint8_t> f32_le(float v) {
  std::uint32_t b;
  std::memcpy(&b, &v, 4);
  return {std::uint8_t(b), std::uint8_t(b >> 8), std::uint8_t(b >> 16), std::uint8_t(b >> 24)};
}

inline std::vector<ClassInput> c_scene_inputs() {
  std::vector<ClassInput> v;
  const std::vector<std::uint8_t> plan = {0x07, 1, 0, 0, 0};  // dfp_plan, the model's defaults, seed 1
  v.push_back({"c_scene", "valid_plan_dfp.bin", c_scene_program(Arch::dfp, {}, plan), ""});
  v.push_back({"c_scene", "valid_plan_dp.bin", c_scene_program(Arch::dp, {}, plan), ""});
  {  // lanes (key 3) with value 5 raw-set to NaN, then a plan
    std::vector<std::uint8_t> e = {0x80, 3, 1, 5, 0, 0, 0};
    auto nan = f32_le(NAN);
    e.insert(e.end(), nan.begin(), nan.end());
    v.push_back({"c_scene", "nan_scene_value.bin", c_scene_program(Arch::dfp, e, plan),
                 "scene: key 'lanes' value nan at flat index 5 is not finite"});
  }
  {  // dfp_plan with beta = -1e30 (was planned)
    std::vector<std::uint8_t> t = {0x27};
    auto b = f32_le(-1e30f);
    t.insert(t.end(), b.begin(), b.end());
    t.insert(t.end(), {1, 0, 0, 0});
    v.push_back({"c_scene", "beta_minus_1e30.bin", c_scene_program(Arch::dfp, {}, t),
                 "plan: history_anneal_beta = " + g9(-1e30f) + ": expected 0 .. 100"});
  }
  // A shape of 2 x INT64_MAX: refused before a value is read.
  v.push_back({"c_scene", "shape_overflow.bin", c_scene_program(Arch::dfp, {0x40, 3, 2, 0xff, 0xff, 0}, {}),
               "dfp_scene_set: key 'lanes': the shape has too many values"});
  // Steps out of range (-2).
  v.push_back({"c_scene", "steps_minus_2.bin", c_scene_program(Arch::dfp, {}, {0x87, 0, 1, 0, 0, 0}),
               "plan: steps = -2: expected 1 .. 20 (PlannerOptions::max_steps)"});
  return v;
}

}  // namespace class_detail

inline std::vector<ClassInput> class_inputs() {
  std::vector<ClassInput> all;
  for (auto* f : {class_detail::pth_inputs, class_detail::safetensors_inputs, class_detail::args_inputs,
                  class_detail::model_inputs, class_detail::npz_inputs, class_detail::c_scene_inputs})
    for (auto& x : f()) all.push_back(std::move(x));
  return all;
}

}  // namespace dfp::fuzz
