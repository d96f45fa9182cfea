#include <doctest/doctest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include "tests/io/io_test_util.h"

using namespace dfp::io;
using namespace dfp::io::test;

namespace {

std::vector<std::uint8_t> npy(const std::string& header, const std::vector<std::uint8_t>& data, int major = 1) {
  std::vector<std::uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', static_cast<std::uint8_t>(major), 0};
  const std::size_t n = header.size();
  out.push_back(static_cast<std::uint8_t>(n));
  out.push_back(static_cast<std::uint8_t>(n >> 8));
  if (major > 1) {
    out.push_back(static_cast<std::uint8_t>(n >> 16));
    out.push_back(static_cast<std::uint8_t>(n >> 24));
  }
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

std::string err(const std::vector<std::uint8_t>& z, const std::string& name = "t.npz") {
  return error_of([&] { read_npz(z.data(), z.size(), name); });
}

}  // namespace

TEST_CASE("npz: golden scene keys, shapes, dtypes; strings skipped") {
  std::vector<std::string> skipped;
  const TensorMap m = read_npz(data_path("dfp_small/scene_0.npz"), &skipped);
  std::sort(skipped.begin(), skipped.end());
  CHECK(skipped == std::vector<std::string>{"map_name", "token"});
  const std::vector<std::pair<std::string, std::vector<std::int64_t>>> f32 = {
      {"ego_current_state", {10}},          {"ego_agent_future", {80, 3}},
      {"neighbor_agents_past", {16, 21, 11}}, {"neighbor_agents_future", {16, 80, 3}},
      {"static_objects", {5, 10}},          {"lanes", {40, 20, 12}},
      {"lanes_speed_limit", {40, 1}},       {"route_lanes", {10, 20, 12}},
      {"route_lanes_speed_limit", {10, 1}}, {"ego_agent_past", {21, 4}}};
  CHECK(m.size() == f32.size() + 2);
  for (const auto& [k, shape] : f32) {
    REQUIRE_MESSAGE(m.count(k), k);
    CHECK(m.at(k).dtype == DType::f32);
    CHECK(m.at(k).shape == shape);
    CHECK(m.at(k).bytes.size() == static_cast<std::size_t>(m.at(k).numel()) * 4);
  }
  for (const char* k : {"lanes_has_speed_limit", "route_lanes_has_speed_limit"}) {
    REQUIRE(m.count(k));
    CHECK(m.at(k).dtype == DType::boolean);
    for (std::uint8_t b : m.at(k).bytes) CHECK(b <= 1);
  }
  CHECK(m.at("lanes_has_speed_limit").shape == std::vector<std::int64_t>{40, 1});
  CHECK(m.at("route_lanes_has_speed_limit").shape == std::vector<std::int64_t>{10, 1});

  const TensorMap noise = read_npz(data_path("dfp_small/noise.npz"));
  CHECK(noise.size() == 3);
  CHECK(noise.at("x_T").shape == std::vector<std::int64_t>{4, 80});
  CHECK(noise.at("eps_u").shape == std::vector<std::int64_t>{11, 1, 80});
  CHECK(noise.at("eps_g").shape == std::vector<std::int64_t>{11, 1, 80});
}

TEST_CASE("npz: write_npz round-trips") {
  TensorMap a = read_npz(data_path("dfp_small/scene_0.npz"));
  RawTensor i64;
  i64.dtype = DType::i64;
  i64.shape = {3};
  i64.bytes = raw_bytes(std::vector<std::int64_t>{-1, 0, 1LL << 50});
  a["scene_0/ints"] = i64;
  RawTensor h;
  h.dtype = DType::f16;
  h.shape = {};
  h.bytes = raw_bytes(std::vector<std::uint16_t>{0x3c00});
  a["half_scalar"] = h;
  RawTensor e;
  e.dtype = DType::u8;
  e.shape = {0, 3};
  a["empty"] = e;
  for (DType dt : {DType::i32, DType::i16, DType::i8}) {
    RawTensor t;
    t.dtype = dt;
    t.shape = {2, 1};
    t.bytes.assign(2 * dtype_size(dt), 0x7f);
    a[std::string("t_") + dtype_name(dt)] = t;
  }
  const std::string path = std::string(DFP_BINARY_DIR) + "/test_io_roundtrip_" + std::to_string(::getpid()) + ".npz";
  write_npz(path, a);
  const std::vector<std::uint8_t> bytes = read_file(path);
  std::filesystem::remove(path);
  CHECK(bytes == write_npz_bytes(a));
  const TensorMap b = read_npz(bytes.data(), bytes.size(), "rt.npz");
  REQUIRE(b.size() == a.size());
  for (const auto& [k, t] : a) {
    REQUIRE_MESSAGE(b.count(k), k);
    CHECK(b.at(k).dtype == t.dtype);
    CHECK(b.at(k).shape == t.shape);
    CHECK(b.at(k).bytes == t.bytes);
  }
  // npy 1.0 members, data 64-aligned, header '\n'-terminated
  ZipReader z(bytes.data(), bytes.size(), "rt.npz");
  for (std::size_t i = 0; i < z.size(); ++i) {
    const std::vector<std::uint8_t> m = z.read(i);
    REQUIRE(m.size() >= 10);
    CHECK(m[6] == 1);
    CHECK(m[7] == 0);
    const std::size_t data_off = 10 + (m[8] | (m[9] << 8));
    CHECK(data_off % 64 == 0);
    CHECK(m[data_off - 1] == '\n');
  }
  const std::vector<std::uint8_t> first = z.read(static_cast<std::size_t>(z.find("ego_agent_future.npy")));
  const std::string hdr = "{'descr': '<f4', 'fortran_order': False, 'shape': (80, 3), }";
  REQUIRE(first.size() == 128 + 80 * 3 * 4);
  CHECK(std::string(first.begin() + 10, first.begin() + 128) == hdr + std::string(128 - 10 - hdr.size() - 1, ' ') + "\n");
  RawTensor bf;
  bf.dtype = DType::bf16;
  bf.shape = {1};
  bf.bytes = {0, 0};
  CHECK(error_of([&] { write_npz(path, {{"b", bf}}); }) == path + ": write_npz: 'b': bf16 has no NumPy dtype");
  RawTensor bad;
  bad.shape = {3};
  bad.bytes = {0, 0, 0, 0};
  CHECK(error_of([&] { write_npz_bytes({{"bad", bad}}); }) == "write_npz: 'bad': holds 4 bytes, shape [3] of f32 needs 12");
  CHECK_FALSE(std::filesystem::exists(path));
}

TEST_CASE("npz: npy variants (fortran order, v2/v3, big-endian, 1-d/0-d)") {
  const std::vector<float> f = {0, 1, 2, 3, 4, 5};  // F order of [[0, 2, 4], [1, 3, 5]]
  const std::vector<std::uint8_t> be = {0x3f, 0x80, 0, 0, 0xc0, 0, 0, 0};  // >f4 1, -2
  const auto z = build_zip({
      {"fort.npy", npy("{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }\n", raw_bytes(f))},
      {"v2.npy", npy("{'descr': '<i4', 'fortran_order': False, 'shape': (2,), }\n", raw_bytes(std::vector<std::int32_t>{7, -7}), 2)},
      {"v3.npy", npy("{\"descr\": \"|u1\", \"fortran_order\": False, \"shape\": (3L,)}\n", {9, 8, 7}, 3)},
      {"be.npy", npy("{'descr': '>f4', 'fortran_order': False, 'shape': (2,), }\n", be)},
      {"scalar.npy", npy("{'descr': '<f8', 'fortran_order': False, 'shape': (), }\n", raw_bytes(std::vector<double>{2.5}))},
      {"obj.npy", npy("{'descr': '|O', 'fortran_order': False, 'shape': (1,), }\n", {0x80, 0x02})},
      {"rec.npy", npy("{'descr': [('a', '<f4'), ('b', '<i8')], 'fortran_order': False, 'shape': (1,), }\n", {})},
      {"u4.npy", npy("{'descr': '<u4', 'fortran_order': False, 'shape': (1,), }\n", {0, 0, 0, 0})},
  });
  std::vector<std::string> skipped;
  const TensorMap m = read_npz(z.data(), z.size(), "v.npz", &skipped);
  std::sort(skipped.begin(), skipped.end());
  CHECK(skipped == std::vector<std::string>{"obj", "rec", "u4"});
  CHECK(values_of<float>(m.at("fort")) == std::vector<float>{0, 2, 4, 1, 3, 5});
  CHECK(m.at("fort").shape == std::vector<std::int64_t>{2, 3});
  CHECK(values_of<std::int32_t>(m.at("v2")) == std::vector<std::int32_t>{7, -7});
  CHECK(m.at("v3").bytes == std::vector<std::uint8_t>{9, 8, 7});
  CHECK(values_of<float>(m.at("be")) == std::vector<float>{1, -2});
  CHECK(values_of<double>(m.at("scalar")) == std::vector<double>{2.5});
  CHECK(m.at("scalar").shape.empty());
}

TEST_CASE("npz: truncated archive and truncated member") {
  const std::vector<std::uint8_t> good = read_file(data_path("dfp_small/scene_0.npz"));
  const std::vector<std::uint8_t> half(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(good.size() / 2));
  CHECK(err(half) == "t.npz: cannot read zip archive: Not a zip archive");
  const auto z = build_zip({{"a.npy", npy("{'descr': '<f4', 'fortran_order': False, 'shape': (10,), }\n",
                                          std::vector<std::uint8_t>(12))}});
  CHECK(err(z) == "t.npz: 'a': data holds 12 bytes, shape [10] of '<f4' needs 40");
  const auto z2 = build_zip({{"scene_0/lanes.npy", npy("{'descr': '|b1', 'fortran_order': True, 'shape': (40, 20, 12), }\n",
                                                       std::vector<std::uint8_t>(9599))}});
  CHECK(err(z2) == "t.npz: 'scene_0/lanes': data holds 9599 bytes, shape [40, 20, 12] of '|b1' needs 9600");
}

TEST_CASE("npz: bad npy headers") {
  auto one = [](const std::vector<std::uint8_t>& member) { return err(build_zip({{"a.npy", member}})); };
  CHECK(one(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 80) ", {})) ==
        "t.npz: 'a': bad .npy header at column 58: expected ',' or '}', found end of header in "
        "\"{'descr': '<f4', 'fortran_order': False, 'shape': (4, 80)\"");
  CHECK(one(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 80), }\n", {})) ==
        "t.npz: 'a': data holds 0 bytes, shape [4, 80] of '<f4' needs 1280");
  CHECK(one(npy("{'descr': '<f4', 'fortran_order': 0, 'shape': (4,), }\n", {})) ==
        "t.npz: 'a': bad .npy header: 'fortran_order' is not True or False");
  CHECK(one(npy("{'descr': '<f4', 'shape': (4,), }\n", {})) == "t.npz: 'a': bad .npy header: missing key 'fortran_order'");
  CHECK(one(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4,), 'x': 1}\n", {})) ==
        "t.npz: 'a': bad .npy header: unexpected key 'x'");
  CHECK(one(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (-4,), }\n", {})) ==
        "t.npz: 'a': bad .npy header: 'shape' is not a tuple of non-negative integers");
  CHECK(one(npy("{'descr': __import__('os'), }\n", {})) ==
        "t.npz: 'a': bad .npy header at column 10: unexpected character '_' in \"{'descr': __import__('os'), }\"");
  std::vector<std::uint8_t> bad_magic = npy("{}", {});
  bad_magic[1] = 'X';
  CHECK(one(bad_magic) == "t.npz: 'a': not a .npy member (no \\x93NUMPY magic)");
  std::vector<std::uint8_t> v9 = npy("{}", {});
  v9[6] = 9;
  CHECK(one(v9) == "t.npz: 'a': unsupported .npy version 9.0 (1.0, 2.0 and 3.0 are supported)");
  std::vector<std::uint8_t> long_header = npy("{}", {});
  long_header[8] = 0xff;
  CHECK(one(long_header) == "t.npz: 'a': .npy header length 255 exceeds the member size 12");
}

TEST_CASE("npz: deflated members (np.savez_compressed) and a corrupted member") {
  const TensorMap a = read_npz(data_path("dfp_small/noise.npz"));
  std::vector<ZipMember> members;
  const std::vector<std::uint8_t> stored = write_npz_bytes(a);
  ZipReader src(stored.data(), stored.size(), "stored.npz");
  for (std::size_t i = 0; i < src.size(); ++i) members.push_back({src.entry_name(i), src.read(i)});
  const std::vector<std::uint8_t> deflated = build_zip(members, true);
  CHECK(deflated.size() < stored.size());
  const TensorMap b = read_npz(deflated.data(), deflated.size(), "deflated.npz");
  REQUIRE(b.size() == a.size());
  for (const auto& [k, t] : a) CHECK(b.at(k).bytes == t.bytes);

  // flip one data byte of the stored archive: libzip's CRC check catches it
  std::vector<std::uint8_t> bad = stored;
  bad[200] ^= 0x55;
  CHECK(err(bad, "crc.npz") == "crc.npz: zip entry 'eps_g.npy': read failed: CRC error");
}
