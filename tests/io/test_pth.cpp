#include <doctest/doctest.h>

#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <new>

#include "tests/io/io_test_util.h"
#include "tests/reliability/child.h"

using namespace dfp::io;
using namespace dfp::io::test;

namespace {

std::vector<float> iota_f(int n, float start = 0) {
  std::vector<float> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = start + static_cast<float>(i);
  return v;
}

// {key: tensor} state dict of one f32 tensor on storage "0".
Pickle one_tensor(const std::string& key, std::int64_t numel, std::int64_t offset, std::vector<std::int64_t> size,
                  std::vector<std::int64_t> stride) {
  Pickle p;
  p.proto().empty_dict().mark().str(key).tensor("0", numel, offset, size, stride).setitems().stop();
  return p;
}

}  // namespace

TEST_CASE("pth: dfp_small model.pth and model.safetensors agree") {
  const TensorMap pth = read_pth(data_path("dfp_small/model.pth"));
  const TensorMap st = read_safetensors(data_path("dfp_small/model.safetensors"));
  CHECK(pth.size() == 202);
  REQUIRE(pth.size() == st.size());
  auto a = pth.begin();
  auto b = st.begin();
  int mismatches = 0;
  for (; a != pth.end(); ++a, ++b) {
    if (a->first != b->first || a->second.dtype != b->second.dtype || a->second.shape != b->second.shape ||
        a->second.bytes != b->second.bytes) {
      ++mismatches;
      MESSAGE("mismatch: " << a->first << " vs " << b->first);
    }
    CHECK(a->first.rfind("module.", 0) == std::string::npos);
    CHECK(a->second.dtype == DType::f32);
    CHECK(a->second.bytes.size() == static_cast<std::size_t>(a->second.numel()) * 4);
  }
  CHECK(mismatches == 0);
  REQUIRE(pth.count("decoder.decoder.dit.blocks.0.adaLN_modulation.1.weight"));
  CHECK(pth.at("decoder.decoder.dit.blocks.0.adaLN_modulation.1.weight").shape == std::vector<std::int64_t>{1152, 128});
}

TEST_CASE("pth: dp_small model_full.pth (training checkpoint layout) reads its EMA state dict") {
  const TensorMap m = read_pth(data_path("dp_small/model_full.pth"));
  CHECK(m.size() == 214);
  REQUIRE(m.count("encoder.encoder.neighbor_encoder.type_emb.weight"));
  const RawTensor& t = m.at("encoder.encoder.neighbor_encoder.type_emb.weight");
  CHECK(t.shape == std::vector<std::int64_t>{128, 3});
  CHECK(t.dtype == DType::f32);
  CHECK(t.bytes.size() == 128 * 3 * 4);
  for (const auto& [k, v] : m) {
    CHECK(k.rfind("module.", 0) == std::string::npos);
    CHECK(v.bytes.size() == static_cast<std::size_t>(v.numel()) * dtype_size(v.dtype));
  }
}

TEST_CASE("pth: views (offset, strides), shared storages, dtypes") {
  // Storage "0": 12 floats 0..11; "1": 4 halves; "2": 3 longs.
  Pickle p;
  p.proto().empty_dict().put(0).mark();
  p.str("module.full").tensor("0", 12, 0, {3, 4}, {4, 1});
  p.str("module.t").tensor("0", 12, 1, {4, 2}, {1, 4});  // transpose-like view with offset
  p.str("module.row").tensor("0", 12, 8, {4}, {1});       // shares storage 0
  p.str("module.scalar").tensor("0", 12, 11, {}, {});
  p.str("module.bcast").tensor("0", 12, 2, {2, 3}, {0, 1});  // stride 0
  p.str("module.empty").tensor("0", 12, 0, {0, 5}, {5, 1});
  p.str("half").tensor("1", 4, 0, {4}, {1}, "HalfStorage");
  p.str("long").tensor("2", 3, 0, {3}, {1}, "LongStorage");
  p.str("note").str("not a tensor");
  p.str("n").integer(5);
  p.setitems().stop();
  const std::vector<std::uint16_t> halves = {0x3c00, 0xc000, 0x0001, 0x7c00};
  const std::vector<std::int64_t> longs = {-1, 2, 1LL << 40};
  const auto zip = pth_zip(p, {{"0", raw_bytes(iota_f(12))}, {"1", raw_bytes(halves)}, {"2", raw_bytes(longs)}});
  const TensorMap m = read_pth(zip.data(), zip.size(), "views.pth");
  CHECK(m.size() == 8);
  CHECK(values_of<float>(m.at("full")) == iota_f(12));
  CHECK(m.at("full").shape == std::vector<std::int64_t>{3, 4});
  CHECK(values_of<float>(m.at("t")) == std::vector<float>{1, 5, 2, 6, 3, 7, 4, 8});
  CHECK(values_of<float>(m.at("row")) == std::vector<float>{8, 9, 10, 11});
  CHECK(values_of<float>(m.at("scalar")) == std::vector<float>{11});
  CHECK(m.at("scalar").shape.empty());
  CHECK(values_of<float>(m.at("bcast")) == std::vector<float>{2, 3, 4, 2, 3, 4});
  CHECK(m.at("empty").bytes.empty());
  CHECK(m.at("empty").shape == std::vector<std::int64_t>{0, 5});
  CHECK(m.at("half").dtype == DType::f16);
  CHECK(m.at("half").to_f32()[1] == -2.0f);
  CHECK(m.at("long").dtype == DType::i64);
  CHECK(values_of<std::int64_t>(m.at("long")) == longs);
}

TEST_CASE("pth: state dict selection and training-checkpoint values") {
  auto sd = [](Pickle& p, const std::string& key, const std::string& storage) {
    p.global("collections", "OrderedDict").empty_tuple().reduce().mark();
    p.str(key).tensor(storage, 2, 0, {2}, {1});
    p.setitems();
    // OrderedDict._metadata, as state_dict() attaches it
    p.empty_dict().str("_metadata").ordered_dict().mark().str("").empty_dict().str("version").integer(1).setitem();
    p.setitems().setitem().build();
  };
  const std::vector<ZipMember> storages = {{"0", raw_bytes(std::vector<float>{1, 2})},
                                           {"1", raw_bytes(std::vector<float>{3, 4})}};
  {
    Pickle p;
    p.proto().empty_dict().mark();
    p.str("epoch").integer(500).str("loss").real(0.0123).str("wandb_id").none();
    p.str("lst").empty_list().integer(1).append().mark().integer(2).real(3.5).appends();
    p.str("model");
    sd(p, "module.w", "0");
    p.str("ema_state_dict");
    sd(p, "module.w", "1");
    p.str("flags").boolean(true).boolean(false).none().tuple3();
    p.setitems().stop();
    const auto z = pth_zip(p, storages);
    const TensorMap m = read_pth(z.data(), z.size(), "ema.pth");
    REQUIRE(m.size() == 1);
    CHECK(values_of<float>(m.at("w")) == std::vector<float>{3, 4});  // EMA preferred
  }
  {
    Pickle p;
    p.proto().empty_dict().mark().str("epoch").integer(3).str("model");
    sd(p, "module.w", "0");
    p.str("ema_state_dict").none();
    p.setitems().stop();
    const auto z = pth_zip(p, storages);
    const TensorMap m = read_pth(z.data(), z.size(), "model.pth");
    CHECK(values_of<float>(m.at("w")) == std::vector<float>{1, 2});
  }
  {
    Pickle p;
    p.proto();
    sd(p, "w", "1");
    p.stop();
    const auto z = pth_zip(p, storages, "some_root");
    CHECK(values_of<float>(read_pth(z.data(), z.size(), "plain.pth").at("w")) == std::vector<float>{3, 4});
  }
}

TEST_CASE("pth: truncated zip") {
  const std::vector<std::uint8_t> good = read_file(data_path("dfp_small/model.pth"));
  const std::vector<std::uint8_t> half(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(good.size() / 2));
  CHECK(error_of([&] { read_pth(half.data(), half.size(), "trunc.pth"); }) ==
        "trunc.pth: cannot read zip archive: Not a zip archive");
  const std::vector<std::uint8_t> cut(good.begin(), good.end() - 10);
  CHECK(error_of([&] { read_pth(cut.data(), cut.size(), "cut.pth"); }) ==
        "cut.pth: cannot read zip archive: Not a zip archive");
  CHECK(error_of([&] { read_pth(good.data(), 0, "empty.pth"); }) ==
        "empty.pth: cannot read zip archive: empty file");
}

TEST_CASE("pth: code-executing globals are refused and never run") {
  const std::string marker = "/tmp/dfp_io_pwned_" + std::to_string(::getpid());
  std::filesystem::remove(marker);
  const std::string tail = " (only collections.OrderedDict, torch._utils._rebuild_tensor_v2 and torch.*Storage are allowed)";
  for (const auto& [module, name] : std::vector<std::pair<std::string, std::string>>{
           {"os", "system"}, {"posix", "system"}, {"builtins", "eval"}, {"subprocess", "call"}}) {
    Pickle p;
    p.proto().global(module, name).str("touch " + marker).tuple1().reduce().stop();
    const auto z = pth_zip(p);
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "evil.pth"); }) ==
          "evil.pth: data.pkl: forbidden global '" + module + "." + name + "' at byte 2" + tail);
    CHECK_FALSE(std::filesystem::exists(marker));
  }
  {  // inside an otherwise valid state dict
    Pickle p;
    p.proto().empty_dict().mark().str("w").tensor("0", 2, 0, {2}, {1});
    const std::size_t at = p.b.size() + 6;  // after BINUNICODE 'x'
    p.str("x").global("os", "system").str("touch " + marker).tuple1().reduce().setitems().stop();
    const auto z = pth_zip(p, {{"0", raw_bytes(std::vector<float>{1, 2})}});
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "evil.pth"); }) ==
          "evil.pth: data.pkl: forbidden global 'os.system' at byte " + std::to_string(at) + tail);
    CHECK_FALSE(std::filesystem::exists(marker));
  }
  {  // an allowed global cannot be called with arbitrary arguments
    Pickle p;
    p.proto().global("torch", "FloatStorage").str("touch " + marker).tuple1();
    const std::size_t at = p.b.size();
    p.reduce().stop();
    const auto z = pth_zip(p);
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "evil.pth"); }) ==
          "evil.pth: data.pkl: REDUCE: cannot call 'torch.FloatStorage' at byte " + std::to_string(at));
  }
  {
    Pickle p;
    p.proto().global("collections", "OrderedDict").str("x").tuple1();
    const std::size_t at = p.b.size();
    p.reduce().stop();
    const auto z = pth_zip(p);
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "evil.pth"); }) ==
          "evil.pth: data.pkl: REDUCE: collections.OrderedDict called with 1 arguments, expected none at byte " +
              std::to_string(at));
  }
  {
    Pickle p;
    p.proto().global("torch", "ComplexFloatStorage").stop();
    const auto z = pth_zip(p);
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "c.pth"); }) ==
          "c.pth: data.pkl: unsupported storage type 'torch.ComplexFloatStorage' at byte 2 (RawTensor holds float, "
          "double, half, bfloat16, long, int, short, char, byte and bool storages)");
  }
  CHECK_FALSE(std::filesystem::exists(marker));
}

TEST_CASE("pth: unsupported opcodes") {
  {  // INST: instantiates module.name in protocol 0
    Pickle p;
    p.proto().op('i').raw("os\nsystem\n").stop();
    const auto z = pth_zip(p);
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "op.pth"); }) ==
          "op.pth: data.pkl: unsupported pickle opcode 0x69 ('i') at byte 2");
  }
  {  // STACK_GLOBAL (protocol 4)
    Pickle p;
    p.proto().empty_dict().short_str("os").short_str("system").op(0x93).stop();
    const auto z = pth_zip(p);
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "op.pth"); }) ==
          "op.pth: data.pkl: unsupported pickle opcode 0x93 at byte 15");
  }
}

TEST_CASE("pth: storage too small") {
  {  // the view needs more than the storage declares
    const auto z = pth_zip(one_tensor("module.w", 8, 0, {4, 4}, {4, 1}), {{"0", raw_bytes(iota_f(8))}});
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "small.pth"); }) ==
          "small.pth: tensor 'module.w': storage 'archive/data/0' too small: the view (offset 0, size [4, 4], "
          "stride [4, 1], f32) needs 16 x 4 = 64 bytes, the storage has 32");
  }
  {  // offset pushes the view past the end
    const auto z = pth_zip(one_tensor("w", 8, 5, {4}, {1}), {{"0", raw_bytes(iota_f(8))}});
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "small.pth"); }) ==
          "small.pth: tensor 'w': storage 'archive/data/0' too small: the view (offset 5, size [4], "
          "stride [1], f32) needs 9 x 4 = 36 bytes, the storage has 32");
  }
  {  // the zip entry is shorter than the pickle's numel
    const auto z = pth_zip(one_tensor("w", 8, 0, {8}, {1}), {{"0", raw_bytes(iota_f(4))}});
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "short.pth"); }) ==
          "short.pth: tensor 'w': storage 'archive/data/0' holds 16 bytes, expected 32 (8 x f32)");
  }
  {
    const auto z = pth_zip(one_tensor("w", 8, 0, {8}, {1}));
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "missing.pth"); }) ==
          "missing.pth: tensor 'w': storage entry 'archive/data/0' is not in the archive");
  }
  {
    const auto z = pth_zip(one_tensor("w", 8, 0, {2}, {-1}), {{"0", raw_bytes(iota_f(8))}});
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "neg.pth"); }) ==
          "neg.pth: tensor 'w': invalid view (offset 0, size [2], stride [-1])");
  }
}

TEST_CASE("pth: malformed pickles") {
  auto err = [](const Pickle& p) {
    const auto z = pth_zip(p);
    return error_of([&] { read_pth(z.data(), z.size(), "m.pth"); });
  };
  {
    Pickle p;
    p.proto().empty_dict().setitem().stop();
    CHECK(err(p) == "m.pth: data.pkl: stack underflow in SETITEM at byte 3");
  }
  {
    Pickle p;
    p.proto().empty_dict().get(7).stop();
    CHECK(err(p) == "m.pth: data.pkl: memo index 7 not defined at byte 3");
  }
  {
    Pickle p;
    p.proto().empty_dict().long_get(70000).stop();
    CHECK(err(p) == "m.pth: data.pkl: memo index 70000 not defined at byte 3");
  }
  {
    Pickle p;
    p.proto().mark().tuple().tuple().stop();
    CHECK(err(p) == "m.pth: data.pkl: no MARK for TUPLE at byte 4");
  }
  {
    Pickle p;
    p.proto().empty_dict();
    CHECK(err(p) == "m.pth: data.pkl: pickle ended without STOP at byte 3");
  }
  {
    Pickle p;
    p.proto().op('X').u32(1000).raw("abc");
    CHECK(err(p) == "m.pth: data.pkl: truncated BINUNICODE (needs 1000 bytes, 3 left) at byte 2");
  }
  {
    Pickle p;
    p.proto().empty_list();
    for (int i = 0; i < 300; ++i) p.tuple1();
    p.stop();
    CHECK(err(p) == "m.pth: data.pkl: nesting deeper than 256 at byte 258");
  }
  {  // a dict made to contain itself is harmless
    Pickle p;
    p.proto().empty_dict().put(0).str("self").get(0).setitem().stop();
    CHECK(err(p) == "m.pth: data.pkl: the state dict (top-level dict) holds no tensors");
  }
  {
    Pickle p;
    p.proto().empty_list().empty_dict().build().stop();
    CHECK(err(p) == "m.pth: data.pkl: BUILD of a dict on a list (only {'_metadata': ...} on an OrderedDict is "
                    "accepted) at byte 4");
  }
  {
    Pickle p;
    p.proto().empty_list().stop();
    CHECK(err(p) == "m.pth: data.pkl: top-level object is a list, expected a dict");
  }
  {
    Pickle p;
    p.proto().empty_dict().str("model").integer(3).setitem().stop();
    CHECK(err(p) == "m.pth: data.pkl: 'model' is an int, expected a dict");
  }
  {
    Pickle p;
    p.proto().empty_dict().mark().str("w").global("torch._utils", "_rebuild_tensor_v2").integer(1).tuple1();
    const std::size_t at = p.b.size();
    p.reduce().setitems().stop();
    CHECK(err(p) == "m.pth: data.pkl: _rebuild_tensor_v2 called with 1 arguments, expected 6 or 7 at byte " + std::to_string(at));
  }
}

TEST_CASE("pth: archive layout errors") {
  {
    const auto z = build_zip({{"a/b.txt", bytes_of("hello")}});
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "no.pth"); }) ==
          "no.pth: no data.pkl in the archive (not a torch.save file)");
  }
  {
    Pickle p;
    p.proto().empty_dict().stop();
    const auto z = build_zip({{"archive/data.pkl", p.b}, {"archive/byteorder", bytes_of("big")}});
    CHECK(error_of([&] { read_pth(z.data(), z.size(), "be.pth"); }) ==
          "be.pth: byteorder is 'big', only 'little' is supported");
  }
  {
    Pickle p;
    p.proto().empty_dict().mark().str("w").tensor("0", 2, 0, {2}, {1}).setitems().stop();
    const auto z = build_zip({{"archive/data.pkl", p.b},
                              {"archive/byteorder", bytes_of("little")},
                              {"archive/data/0", raw_bytes(std::vector<float>{1, 2})}});
    CHECK(read_pth(z.data(), z.size(), "le.pth").size() == 1);
  }
  {
    const std::vector<std::uint8_t> legacy = {0x80, 0x02, 0x8a, 0x0a};
    CHECK(error_of([&] { read_pth(legacy.data(), legacy.size(), "old.pth"); }) ==
          "old.pth: legacy (non-zip) torch.save format is not supported; re-save with torch >= 1.6");
  }
}

TEST_CASE("pth: other inert opcodes (LONG1, BINBYTES, MEMOIZE, FRAME, NEWOBJ, lists)") {
  Pickle p;
  p.proto().op(0x95);
  for (int k = 0; k < 8; ++k) p.op(0);  // FRAME with a (meaningless) length
  p.empty_dict().op(0x94);             // MEMOIZE -> memo[0]
  p.mark();
  p.str("w").tensor("0", 2, 0, {2}, {1});
  p.str("neg").op(0x8a).op(2).op(0x00).op(0xff);           // LONG1 -256
  p.str("big").op(0x8a).op(8).raw(std::string(7, '\xff')).op(0x7f);  // LONG1 2^63-1
  p.str("zero").op(0x8a).op(0);                            // LONG1 0
  p.str("bytes").op('C').op(3).raw("abc").str("more").op('B').u32(2).raw("xy");
  p.str("od").global("collections", "OrderedDict").empty_tuple().op(0x81);  // NEWOBJ
  p.str("lst").empty_list().mark().integer(1).str("a").none().appends();
  p.str("ints").empty_dict().mark().integer(0).real(1.5).integer(70000).boolean(true).setitems();
  p.setitems().stop();
  const auto z = pth_zip(p, {{"0", raw_bytes(std::vector<float>{7, 8})}});
  const TensorMap m = read_pth(z.data(), z.size(), "inert.pth");
  REQUIRE(m.size() == 1);
  CHECK(values_of<float>(m.at("w")) == std::vector<float>{7, 8});

  auto err = [](const Pickle& q) {
    const auto zz = pth_zip(q);
    return error_of([&] { read_pth(zz.data(), zz.size(), "e.pth"); });
  };
  {
    Pickle q;
    q.proto().empty_dict().op(0x8a).op(9).raw(std::string(9, '\1')).stop();
    CHECK(err(q) == "e.pth: data.pkl: LONG1 of 9 bytes does not fit 64 bits at byte 3");
  }
  {
    Pickle q;
    q.proto().empty_dict().integer(1).append().stop();
    CHECK(err(q) == "e.pth: data.pkl: APPEND on a dict, expected a list at byte 5");
  }
  {
    Pickle q;
    q.proto().empty_dict().empty_list().integer(1).setitem().stop();
    CHECK(err(q) == "e.pth: data.pkl: SETITEM: unsupported dict key of type list at byte 6");
  }
  {
    Pickle q;
    q.proto().global("torch._utils", "_rebuild_tensor_v2").empty_tuple().op(0x81).stop();
    CHECK(err(q) == "e.pth: data.pkl: NEWOBJ: only collections.OrderedDict can be instantiated at byte 36");
  }
  {
    Pickle q;
    q.proto().mark().str("storage").global("torch", "FloatStorage").str("0").str("cpu").tuple().binpersid().stop();
    CHECK(err(q) == "e.pth: data.pkl: persistent id is not a ('storage', type, key, location, numel) tuple at byte 50");
  }
  {
    Pickle q;
    q.proto().mark().str("storage").str("os.system").str("0").str("cpu").integer(1).tuple().binpersid().stop();
    CHECK(err(q) == "e.pth: data.pkl: persistent id storage type is not a torch.*Storage at byte 46");
  }
  {
    Pickle q;
    q.op(0x80).op(6).stop();
    CHECK(err(q) == "e.pth: data.pkl: unsupported pickle protocol 6 at byte 0");
  }
}

// --- issue 24: budgets for memoised values (bytes and work) ---

namespace {

// A pickle that memoises a 1 MiB string (memo 0) and torch.FloatStorage
// (memo 1), then makes `copies` persistent ids of that key inside one MARK,
// and a tuple of them: the top level is a tuple.
Pickle persid_copies(int copies) {
  Pickle p;
  p.proto().str(std::string(1 << 20, 'k')).put(0).global("torch", "FloatStorage").put(1).mark();
  for (int i = 0; i < copies; ++i) p.mark().str("storage").get(1).get(0).str("cpu").integer(0).tuple().binpersid();
  return p.tuple().stop();
}

}  // namespace

TEST_CASE("pth: a memoised persistent-id key is shared by its storages, not copied") {
  // 4096 storages of one 1 MiB key took 4 GiB as key copies (3.8 GiB peak
  // before failing). Shared, the 4 GiB never exist: in a child with 256 MiB
  // of address space to spare the pickle runs to its real error.
  const auto z = pth_zip(persid_copies(4096));
  const std::string want = "copies.pth: data.pkl: top-level object is a tuple, expected a dict";
#ifndef DFP_TEST_ASAN
  const std::string e = dfp::test::in_child([&] {
    struct rlimit rl;
    long pages = 0;
    if (FILE* s = std::fopen("/proc/self/statm", "r")) {
      if (std::fscanf(s, "%ld", &pages) != 1) pages = 0;
      std::fclose(s);
    }
    rl.rlim_cur = rl.rlim_max = rlim_t(pages) * rlim_t(sysconf(_SC_PAGESIZE)) + (rlim_t(256) << 20);
    if (setrlimit(RLIMIT_AS, &rl) != 0) return std::string("setrlimit failed");
    try {
      return error_of([&] { read_pth(z.data(), z.size(), "copies.pth"); });
    } catch (const std::bad_alloc&) {
      return std::string("bad_alloc");
    }
  });
  CHECK(e == want);
#else
  CHECK(error_of([&] { read_pth(z.data(), z.size(), "copies.pth"); }) == want);  // ASan: no RLIMIT_AS
#endif
}

TEST_CASE("pth: SETITEM of one memoised 1 MiB key, over and over, stops at the work budget") {
  // Each SETITEM copies and hashes its key: 100,000 of them hashed 100 GB
  // (> 30 s) while allocating nothing. The work budget (16 MiB + 64 bytes
  // per pickle byte) stops it after the SETITEMs whose keys fit.
  const std::size_t K = std::size_t(1) << 20;
  Pickle p;
  p.proto().empty_dict().str(std::string(K, 'k')).put(0).none().setitem();
  std::vector<std::size_t> setitem_at = {p.b.size() - 1};
  for (int i = 1; i < 100000; ++i) {
    p.get(0).none().setitem();
    setitem_at.push_back(p.b.size() - 1);
  }
  p.stop();
  const std::size_t n = p.b.size();
  const std::size_t budget = (std::size_t(16) << 20) + 64 * n;
  const std::size_t fit = budget / K;  // SETITEMs that run; the next one is refused
  REQUIRE(fit < 200);
  const auto z = pth_zip(p);
  CHECK(error_of([&] { read_pth(z.data(), z.size(), "setitem.pth"); }) ==
        "setitem.pth: data.pkl: SETITEM: hashing a dict key of 1048576 bytes would exceed the pickle's work budget of " +
            std::to_string(budget) + " bytes touched (16 MiB + 64 per byte of its " + std::to_string(n) +
            ", at most 4294967296; " + std::to_string(fit * K) + " touched by then) at byte " +
            std::to_string(setitem_at[fit]));
}

TEST_CASE("pth: a memoised shape tuple given to tensor after tensor stops at the bytes budget") {
  // Every tensor keeps its size and stride: a memoised tuple of 200,000 ints
  // (400 KB of BINGETs) is 1.6 MB per size, 3.2 MB per tensor, uncounted
  // before (100 tensors: 320 MB from a 400 KB pickle).
  const int R = 200000, tensors = 100;
  Pickle p;
  p.proto().empty_dict().mark();
  std::vector<std::size_t> tensor_at;
  for (int t = 0; t < tensors; ++t) {
    tensor_at.push_back(p.b.size());
    std::string key = "t";
    key += std::to_string(t);
    p.str(key);
    if (t == 0) {
      p.global("torch._utils", "_rebuild_tensor_v2").put(4).mark();
      p.mark().str("storage").global("torch", "FloatStorage").str("0").str("cpu").integer(1).tuple().binpersid().put(5);
      p.integer(0).mark().integer(1).put(2);
      for (int i = 1; i < R; ++i) p.get(2);
      p.tuple().put(3).get(3);
    } else {
      p.get(4).mark().get(5).integer(0).get(3).get(3);
    }
    p.boolean(false).ordered_dict().tuple().reduce();
  }
  p.setitems().stop();
  const std::size_t n = p.b.size();
  const std::size_t budget = (std::size_t(1) << 20) + 128 * n;
  const auto z = pth_zip(p, {{"0", raw_bytes(iota_f(1))}});
  const std::string e = error_of([&] { read_pth(z.data(), z.size(), "shape.pth"); });
  const std::string head = "shape.pth: data.pkl: the pickle's values need more than " + std::to_string(budget) +
                           " bytes (1 MiB + 128 per byte of its " + std::to_string(n) +
                           ", at most 536870912): a tensor's s";
  REQUIRE(e.rfind(head, 0) == 0);
  CHECK(e.find(" of 1600000 bytes with ") != std::string::npos);
  // Refused within the tensors the budget pays for (about budget / 3.2 MB), not after all of them.
  const std::size_t at = std::stoul(e.substr(e.rfind(' ') + 1));
  const std::size_t paid = budget / (2 * 8 * std::size_t(R)) + 2;
  REQUIRE(paid < std::size_t(tensors));
  CHECK(at < tensor_at[paid]);
  CHECK(at > tensor_at[1]);
}

TEST_CASE("pth: a second persistent id of one storage declaring more bytes than the storage holds") {
  // Only the first persistent id of a key was checked against its member: a
  // second one of numel 2^20 let its view read 4 MiB from the 4 bytes read.
  Pickle p;
  p.proto().empty_dict().mark();
  p.str("a").tensor("0", 1, 0, {1}, {1});
  p.str("b").tensor("0", 1 << 20, 0, {1 << 20}, {1});
  p.setitems().stop();
  const auto z = pth_zip(p, {{"0", raw_bytes(iota_f(1))}});
  CHECK(error_of([&] { read_pth(z.data(), z.size(), "twice.pth"); }) ==
        "twice.pth: tensor 'b': storage 'archive/data/0' holds 4 bytes, expected 4194304 (1048576 x f32)");
}
