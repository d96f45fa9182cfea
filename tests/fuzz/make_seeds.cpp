// dfp-fuzz-seeds OUT_DIR: writes the seed corpus of every fuzz target into
// OUT_DIR/<target>/ (the committed tests/fuzz/corpus/ was made with it).
// Every seed named valid_* is accepted by its target (the replay test in
// tests/reliability/ checks that), so the fuzzer starts from inputs that
// reach the deepest checks; the others are small near-misses.
//
// Model files: a real tiny model (dfp-export --random --hidden_dim 16 ...) is
// still ~900 KB, as the mixers' widths are fixed (128 channels, 512 preproj
// hidden). The seeds here are complete, valid model files of tiny sizes in
// which all tensors of one byte size share one zero-filled data vector — the
// format allows it and the loader accepts it — which brings them under 200 KB.
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "model/format.h"
#include <dfp/error.h>
#include <dfp/scene.h>
#include "tests/fuzz/class_inputs.h"
#include "tests/fuzz/entry_points.h"
#include "tests/io/io_test_util.h"

namespace fs = std::filesystem;
using namespace dfp;
using io::ZipMember;
using io::test::Pickle;

namespace {

fs::path g_out;

void write(const std::string& target, const std::string& name, const std::vector<std::uint8_t>& bytes) {
  const fs::path dir = g_out / target;
  fs::create_directories(dir);
  std::ofstream f(dir / name, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!f) throw Error((dir / name).string() + ": write failed");
  std::cout << target << "/" << name << ": " << bytes.size() << " bytes\n";
}

std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

// --- model files ---

// Named *.dfp.bin: the repository ignores *.dfp (built model files).
void model_seeds() {
  const auto dfp = fuzz::class_detail::tiny_model(Arch::dfp, [](Weights&) {});
  const auto dp = fuzz::class_detail::tiny_model(Arch::dp, [](Weights&) {});
  write("model_file", "valid_tiny_dfp.dfp.bin", dfp);
  write("model_file", "valid_tiny_dp.dfp.bin", dp);
  write("model_file", "header_only.dfp.bin", {dfp.begin(), dfp.begin() + 64});
}

// --- .pth ---

void pth_seeds() {
  // A training checkpoint: {'epoch': 3, 'lr': 0.5, 'model': None,
  //  'ema_state_dict': OrderedDict('module.w': [2, 3] f32, 'module.v': view of
  //  the same storage at offset 1 with stride 2, 'h': f16 [2], 'n': i64 [1])}.
  Pickle p;
  p.proto().empty_dict().put(0).mark();
  p.short_str("epoch").integer(3);
  p.short_str("lr").real(0.5);
  p.short_str("flag").boolean(true);
  p.short_str("model").none();
  p.short_str("ema_state_dict").ordered_dict().put(1).mark();
  p.str("module.w").tensor("0", 6, 0, {2, 3}, {3, 1});
  p.str("module.v").tensor("0", 6, 1, {2}, {2});
  p.str("h").tensor("1", 2, 0, {2}, {1}, "HalfStorage");
  p.str("n").tensor("2", 1, 0, {1}, {1}, "LongStorage");
  p.setitems();
  // OrderedDict._metadata, as torch.save writes it.
  p.empty_dict().short_str("_metadata").empty_dict().setitem().build();
  p.setitems().stop();
  const std::vector<float> w = {1, 2, 3, 4, 5, 6};
  const std::vector<std::uint16_t> h = {0x3c00, 0xc000};  // 1, -2
  const std::vector<std::int64_t> n = {7};
  const std::vector<ZipMember> storages = {
      {"0", io::test::raw_bytes(w)}, {"1", io::test::raw_bytes(h)}, {"2", io::test::raw_bytes(n)}};
  std::vector<ZipMember> m;
  m.push_back({"archive/data.pkl", p.b});
  m.push_back({"archive/byteorder", bytes_of("little")});
  for (const auto& s : storages) m.push_back({"archive/data/" + s.name, s.data});
  m.push_back({"archive/version", bytes_of("3\n")});
  write("pth", "valid_checkpoint.pth", io::build_zip(m));
  write("pth", "valid_checkpoint_deflated.pth", io::build_zip(m, true));
  // A bare state dict in protocol-4 framing with MEMOIZE, LONG1 and BINBYTES.
  Pickle q;
  q.proto();
  q.b[1] = 4;
  q.op(0x95);
  for (int k = 0; k < 8; ++k) q.op(0);
  q.empty_dict().op(0x94).mark();
  q.short_str("x").tensor("0", 6, 0, {3, 2}, {1, 3});
  q.short_str("big").op(0x8a).op(2).op(0x10).op(0x27);  // LONG1 10000
  q.short_str("raw").op('C').op(2).raw("ab");
  q.setitems().stop();
  write("pth", "valid_state_dict_proto4.pth", io::test::pth_zip(q, {{"0", io::test::raw_bytes(w)}}));
}

// --- safetensors ---

void safetensors_seeds() {
  const std::string header =
      R"({"__metadata__":{"format":"pt"},)"
      R"("module.a.weight":{"dtype":"F32","shape":[2,3],"data_offsets":[0,24]},)"
      R"("b":{"dtype":"I64","shape":[2],"data_offsets":[24,40]},)"
      R"("c":{"dtype":"BOOL","shape":[3],"data_offsets":[40,43]},)"
      R"("d":{"dtype":"F16","shape":[1],"data_offsets":[43,45]},)"
      R"("e":{"dtype":"BF16","shape":[1,1],"data_offsets":[45,47]},)"
      R"("empty":{"dtype":"F64","shape":[0,4],"data_offsets":[47,47]}})";
  std::vector<std::uint8_t> out(8);
  for (int k = 0; k < 8; ++k) out[std::size_t(k)] = std::uint8_t(std::uint64_t(header.size()) >> (8 * k));
  out.insert(out.end(), header.begin(), header.end());
  const std::vector<float> a = {1, 2, 3, 4, 5, 6};
  const std::vector<std::int64_t> bv = {-1, 1 << 20};
  auto append = [&](const std::vector<std::uint8_t>& v) { out.insert(out.end(), v.begin(), v.end()); };
  append(io::test::raw_bytes(a));
  append(io::test::raw_bytes(bv));
  append({1, 0, 1});
  append({0x00, 0x3c});
  append({0x80, 0x3f});
  write("safetensors", "valid_mixed_dtypes.safetensors", out);
}

// --- args.json ---

void args_seeds() {
  const std::string stats =
      R"("observation_normalizer":{"ego_current_state":{"mean":[10,0,0,0,0,0,0,0,0,0],"std":[20,20,1,1,20,20,20,20,1,1]},)"
      R"("neighbor_agents_past":{"mean":[10,0,0,0,0,0,0,0,0,0,0],"std":[20,20,1,1,20,20,1,1,1,1,1]},)"
      R"("static_objects":{"mean":[10,0,0,0,0,0,0,0,0,0],"std":[20,20,1,1,1,1,1,1,1,1]},)"
      R"("lanes":{"mean":[10,0,0,0,0,0,0,0,0,0,0,0],"std":[20,20,1,1,1,1,1,1,1,1,1,1]},)"
      R"("lanes_speed_limit":{"mean":[10],"std":[5]},)"
      R"("route_lanes":{"mean":[10,0,0,0,0,0,0,0,0,0,0,0],"std":[20,20,1,1,1,1,1,1,1,1,1,1]}})";
  const std::string sizes =
      R"("hidden_dim":16,"num_heads":2,"encoder_depth":1,"decoder_depth":1,"agent_num":2,"time_len":3,)"
      R"("static_objects_num":1,"lane_num":2,"lane_len":2,"route_num":1,"route_len":2,"future_len":4,)"
      R"("agent_state_dim":11,"static_objects_state_dim":10,"lane_state_dim":12,"route_state_dim":12,)";
  write("args_json", "valid_tiny_dfp.json",
        bytes_of("{\"architecture\":\"dfp\",\"diffusion_model_type\":\"x_start\"," + sizes +
                 R"("history_len":2,"chunk_len":2,"chunk_stride":2,"cfg_weight":0.2,"history_anneal_beta":2.0,)"
                 R"("diffusion_steps":2,"init_noise_std":0.5,)"
                 R"("state_normalizer":{"mean":[[[10,0,0,0]]],"std":[[[20,20,1,1]]]},)" +
                 stats + "}\n"));
  write("args_json", "valid_tiny_dp.json",
        bytes_of("{\"diffusion_model_type\":\"x_start\"," + sizes +
                 R"("predicted_neighbor_num":1,"state_normalizer":{"mean":[[[10,0,0,0]],[[10,0,0,0]]],)"
                 R"("std":[[[20,20,1,1]],[[20,20,1,1]]]},)" +
                 stats + "}\n"));
}

// --- .npz scenes ---

std::vector<std::uint8_t> npy(const std::string& descr, const std::vector<std::int64_t>& shape,
                              const std::vector<std::uint8_t>& data, bool fortran = false) {
  std::string s = "(";
  for (std::size_t k = 0; k < shape.size(); ++k) s += (k ? ", " : "") + std::to_string(shape[k]);
  s += shape.size() == 1 ? ",)" : ")";
  std::string h = "{'descr': '" + descr + "', 'fortran_order': " + (fortran ? "True" : "False") + ", 'shape': " + s + ", }";
  h.append((64 - (10 + h.size() + 1) % 64) % 64, ' ');
  h += '\n';
  std::vector<std::uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, std::uint8_t(h.size()), std::uint8_t(h.size() >> 8)};
  out.insert(out.end(), h.begin(), h.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

void npz_seeds() {
  const Config c = fuzz::scene_config(Arch::dfp);
  const Scene s = Scene::worst_case(c, 3);
  std::vector<ZipMember> m;
  for (const auto& [key, a] : s.arrays()) {
    if (key == "lanes_has_speed_limit") {
      std::vector<std::uint8_t> b;
      for (float v : a.data) b.push_back(v != 0.0f);
      m.push_back({key + ".npy", npy("|b1", a.shape, b)});
    } else if (key == "ego_agent_past") {
      // 7 features per step, as DP's caches carry; stored in Fortran order.
      const std::int64_t T = a.shape[0];
      std::vector<float> f(std::size_t(T) * 7, 0.0f);
      for (std::int64_t t = 0; t < T; ++t)
        for (int i = 0; i < 4; ++i) f[std::size_t(i * T + t)] = a.data[std::size_t(t * 4 + i)];
      m.push_back({key + ".npy", npy("<f4", {T, 7}, io::test::raw_bytes(f), true)});
    } else {
      m.push_back({key + ".npy", npy("<f4", a.shape, io::test::raw_bytes(a.data))});
    }
  }
  m.push_back({"map_name.npy", npy("<U8", {}, bytes_of(std::string("t\0\0\0o\0\0\0w\0\0\0n\0\0\0", 16)))});
  m.push_back({"route_lanes_speed_limit.npy", npy(">f8", {2, 1}, std::vector<std::uint8_t>(16, 0))});
  write("npz_scene", "valid_scene.npz", io::build_zip(m));
  write("npz_scene", "valid_scene_deflated.npz", io::build_zip(m, true));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--max-len") {
    // tools/setup/fuzz.sh reads each target's -max_len here (entry_points.h).
    for (const auto& t : fuzz::kTargets)
      if (t.name == std::string(argv[2])) {
        std::cout << t.max_len << "\n";
        return 0;
      }
    std::cerr << "dfp-fuzz-seeds: unknown target '" << argv[2] << "'\n";
    return 2;
  }
  if (argc != 2) {
    std::cerr << "usage: dfp-fuzz-seeds OUT_DIR          writes the seeds into OUT_DIR/<target>/\n"
                 "       dfp-fuzz-seeds --max-len TARGET  prints the -max_len of a target\n";
    return 2;
  }
  try {
    g_out = argv[1];
    model_seeds();
    pth_seeds();
    safetensors_seeds();
    args_seeds();
    npz_seeds();
    for (const auto& x : fuzz::class_inputs()) write(x.target, x.file, x.bytes);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "dfp-fuzz-seeds: " << e.what() << "\n";
    return 1;
  }
}
