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
