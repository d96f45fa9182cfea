// Each class of hostile input of the second review (issue 13) gets its exact
// error through the fuzz entry point that reads it — the crash, the memory
// bomb, the silently accepted value, the ambiguity — and the seed corpus
// holds every one of them as built (tests/fuzz/class_inputs.h).
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "model/export.h"
#include "model/io/readers.h"
#include "runtime/core/input_checks.h"
#include "tests/common/cases.h"
#include "tests/fuzz/class_inputs.h"
#include "tests/fuzz/entry_points.h"

namespace fs = std::filesystem;
using namespace dfp;

namespace {

const fuzz::Target& target(const char* name) {
  for (const auto& t : fuzz::kTargets)
    if (std::string(t.name) == name) return t;
  FAIL("no fuzz target " << name);
  return fuzz::kTargets[0];
}

}  // namespace

TEST_CASE("each class input gets its exact error through its fuzz entry point") {
  const auto inputs = fuzz::class_inputs();
  CHECK(inputs.size() >= 25);
  for (const auto& x : inputs) {
    CAPTURE(x.file);
    const fuzz::Target& t = target(x.target);
    CHECK_MESSAGE(x.bytes.size() <= t.max_len, "a seed the fuzzer can hold");
    const bool accepted = t.run(x.bytes.data(), x.bytes.size());
    if (x.error.empty()) {
      CHECK_MESSAGE(accepted, fuzz::last_error());
    } else if (x.prefix) {
      CHECK(!accepted);
      CHECK(fuzz::last_error().substr(0, x.error.size()) == x.error);
    } else {
      CHECK(!accepted);
      CHECK(fuzz::last_error() == x.error);
    }
  }
}

TEST_CASE("the seed corpus holds every class input as built") {
  for (const auto& x : fuzz::class_inputs()) {
    CAPTURE(x.file);
    std::ifstream f(fs::path(DFP_FUZZ_DIR) / "corpus" / x.target / x.file, std::ios::binary);
    REQUIRE_MESSAGE(f, "regenerate the corpus: dfp-fuzz-seeds tests/fuzz/corpus");
    const std::vector<std::uint8_t> on_disk{std::istreambuf_iterator<char>(f), {}};
    CHECK(on_disk == x.bytes);
  }
}

TEST_CASE("an .npz member no model reads is never decompressed") {
  // The unused member is 32 MiB of zeros, not a .npy: reading it would fail.
  auto in = fuzz::class_inputs();
  const auto it = std::find_if(in.begin(), in.end(), [](const auto& x) { return x.file == "valid_unused_member_bomb.npz"; });
  REQUIRE(it != in.end());
  std::vector<std::uint8_t> b = it->bytes;
  io::ZipReader z(b.data(), b.size(), "x");
  CHECK(z.entry_size(std::size_t(z.find("extra_zeros.npy"))) == std::uint64_t(32) << 20);
  std::vector<std::string> skipped;
  const Config c = fuzz::scene_config(Arch::dfp);
  io::TensorMap m = io::read_npz(b.data(), b.size(), "s.npz", &skipped, scene_read_limits(c));
  CHECK(m.size() == 8);
  CHECK(skipped == std::vector<std::string>{"extra_zeros"});
  // Unlimited, it is decompressed (32 MiB) and read as a .npy, which it is not.
  CHECK(io::test::error_of([&] { io::read_npz(b.data(), b.size(), "s.npz"); }) ==
        "s.npz: 'extra_zeros': not a .npy member (no \\x93NUMPY magic)");
}

TEST_CASE("dfp-export refuses NaN, Inf and huge weights in a checkpoint, naming the tensor and the index") {
  const Config c = read_args_json(test::data("dfp_small/args.json"));
  const io::TensorMap good = io::read_safetensors(test::data("dfp_small/model.safetensors"));
  const std::string name = "decoder.decoder.dit.blocks.0.mlp.fc1.weight";
  auto with = [&](io::DType dtype, const std::vector<std::uint8_t>& value) {
    io::TensorMap sd = good;
    io::RawTensor& t = sd.at(name);
    if (dtype == io::DType::f16) {  // the tensor as f16 zeros, then the value
      t.dtype = io::DType::f16;
      t.bytes.assign(t.bytes.size() / 2, 0);
    }
    std::copy(value.begin(), value.end(), t.bytes.begin() + 7 * std::ptrdiff_t(io::dtype_size(dtype)));
    return io::test::error_of([&] { weights_from_state_dict(c, sd, "m.safetensors", nullptr); });
  };
  auto f32 = [](float v) { return io::test::raw_bytes(std::vector<float>{v}); };
  const std::string t = "m.safetensors: tensor '" + name + "' value ";
  CHECK(with(io::DType::f32, f32(NAN)) == t + "nan at flat index 7 is not finite");
  CHECK(with(io::DType::f32, f32(-INFINITY)) == t + "-inf at flat index 7 is not finite");
  CHECK(with(io::DType::f32, f32(3e38f)) == t + fuzz::class_detail::g9(3e38f) + " at flat index 7: expected |value| <= 65504");
  CHECK(with(io::DType::f16, {0x00, 0x7c}) == t + "inf at flat index 7 is not finite");
  CHECK(with(io::DType::f32, f32(1.5f)) == "");
}
