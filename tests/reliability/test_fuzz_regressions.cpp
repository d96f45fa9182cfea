// Replays every input under tests/fuzz/regressions/<target>/ (a crash the
// fuzzers found, since fixed) and every seed under tests/fuzz/corpus/<target>/
// through the same entry point the fuzzer ran (tests/fuzz/entry_points.h).
// None may crash or throw anything but dfp::Error (which the entry points
// catch); under the asan-ubsan preset this also runs them under the
// sanitizers. Seeds named valid_* must be accepted, so that the corpus keeps
// reaching the deepest checks as the formats evolve.
#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "model/fp_config.h"
#include <dfp/error.h>
#include "model/io/readers.h"
#include "model/model_file.h"
#include "tests/fuzz/entry_points.h"

namespace fs = std::filesystem;

namespace {

std::vector<std::uint8_t> read_all(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST_CASE("fuzz regressions and seeds replay without a crash") {
  const fs::path root = DFP_FUZZ_DIR;
  std::size_t replayed = 0;
  for (const auto& t : dfp::fuzz::kTargets) {
    const std::string name = t.name;
    CAPTURE(name);
    for (const char* kind : {"regressions", "corpus"}) {
      for (const fs::path& p : files_in(root / kind / t.name)) {
        CAPTURE(p.string());
        const std::vector<std::uint8_t> bytes = read_all(p);
        bool accepted = false;
        CHECK_NOTHROW(accepted = t.run(bytes.data(), bytes.size()));
        if (std::string(kind) == "corpus") {
          CHECK_MESSAGE(bytes.size() < 200 * 1024, "seeds stay small");
          CHECK_MESSAGE(bytes.size() <= t.max_len, "a seed longer than -max_len is cut by the fuzzer");
          if (p.filename().string().rfind("valid_", 0) == 0) CHECK_MESSAGE(accepted, "a valid_* seed is accepted");
        }
        ++replayed;
      }
    }
    CHECK_MESSAGE(!files_in(root / "corpus" / t.name).empty(), "every target has seeds");
  }
  MESSAGE("replayed " << replayed << " inputs");
}

namespace {

std::string error_of(void (*f)(const std::vector<std::uint8_t>&), const std::vector<std::uint8_t>& bytes) {
  try {
    f(bytes);
  } catch (const dfp::Error& e) {
    return e.what();
  }
  return "no error";
}

std::vector<std::uint8_t> regression(const std::string& rel) {
  return read_all(fs::path(DFP_FUZZ_DIR) / "regressions" / rel);
}

void load_model(const std::vector<std::uint8_t>& b) { dfp::ModelFile::from_bytes(b.data(), b.size(), "m.dfp"); }
void read_pth(const std::vector<std::uint8_t>& b) { dfp::io::read_pth(b.data(), b.size(), "bomb.pth"); }
void read_npz(const std::vector<std::uint8_t>& b) { dfp::io::read_npz(b.data(), b.size(), "bomb.npz"); }
void read_safetensors(const std::vector<std::uint8_t>& b) {
  dfp::io::read_safetensors(b.data(), b.size(), "deep.safetensors");
}
void parse_fp(const std::vector<std::uint8_t>& b) {
  dfp::parse_fp_config(std::string(b.begin(), b.end()), "config.yaml");
}
void parse_args(const std::vector<std::uint8_t>& b) {
  dfp::parse_args_json(std::string(b.begin(), b.end()), "args.json");
}

}  // namespace

TEST_CASE("each regression input gets its own clear error") {
  {  // found by fuzz_model_file: UBSan, misaligned int64 load in the shape accessor
    const std::string e = error_of(load_model, regression("model_file/misaligned_shape_vector.dfp.bin"));
    CHECK(e.rfind("m.dfp: tensor '", 0) == 0);
    CHECK(e.find("' has a misaligned shape vector (corrupt model file)") != std::string::npos);
  }
  // Found by review, confirmed by the fuzz targets (UBSan signed overflow,
  // std::length_error), kept as regressions.
  // route_num = route_len = 65536 overflowed int in route_num * route_len; the
  // sizes' limits (include/dfp/sizes.inc) now stop it first.
  CHECK(error_of(load_model, regression("model_file/route_points_overflow.dfp.bin")) ==
        "m.dfp: size route_num = 65536: expected 1 .. 1024");
  CHECK(error_of(parse_args, regression("args_json/predicted_neighbor_num_int_max.json")) ==
        "args.json: size predicted_neighbor_num = 2147483647: expected 0 .. 1024");
  CHECK(error_of(parse_args, regression("args_json/predicted_neighbor_num_negative.json")) ==
        "args.json: size predicted_neighbor_num = -5: expected 0 .. 1024");
  CHECK(error_of(parse_args, regression("args_json/history_len_int_max.json")) ==
        "args.json: size history_len = 2147483647: expected 0 .. 1024");
  CHECK(error_of(parse_args, regression("args_json/hidden_dim_wraps_to_16.json")) ==
        "args.json: 'hidden_dim' = 4294967312 does not fit a 32-bit integer");
  // Review: 16-18 KB deflated pickles that repeat one opcode took 1.2-1.5 GB
  // and 11-13 s (under ASan) before the reader's 8M-object cap; the cap is
  // now 1M and covers the memo, the stack and the marks too.
  CHECK(error_of(read_pth, regression("pth/deflated_values_bomb.pth"))
            .rfind("bomb.pth: data.pkl: more than 1048576 objects at byte ", 0) == 0);
  CHECK(error_of(read_pth, regression("pth/deflated_memoize_bomb.pth"))
            .rfind("bomb.pth: data.pkl: more than 1048576 memo entries at byte ", 0) == 0);
  // Review: a 16 KB deflated .npz whose .npy header is 16 MB of "0," took
  // 1.1 GB and 9 s (under ASan) in the header parser.
  CHECK(error_of(read_npz, regression("npz_scene/deflated_huge_header.npz")) ==
        "bomb.npz: 'lanes': .npy header length 16000056 exceeds 10000 bytes (numpy.load's limit for untrusted files)");
  // Review: JSON nested 10000 deep (20 KB) overflowed the stack under ASan
  // (2M deep crashed dfp-export in release), dumping it for an error message.
  CHECK(error_of(read_safetensors, regression("safetensors/shape_nested_10000_deep.safetensors")) ==
        "deep.safetensors: header nests deeper than 64 levels");
  CHECK(error_of(parse_args, regression("args_json/hidden_dim_nested_10000_deep.json")) ==
        "args.json: JSON nests deeper than 64 levels");
  // Found by fuzz_fp_config (UBSan; SIGFPE in a release build): heads = 0
  // reached hidden_dim % heads before any size check.
  CHECK(error_of(parse_fp, regression("fp_config/heads_zero.yaml")) ==
        "config.yaml: model.model_decoder.heads = 0: expected at least 1");
}
