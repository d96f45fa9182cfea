// One function per fuzzed parser, shared by the libFuzzer targets
// (tests/fuzz/fuzz_<target>.cpp, clang, tools/setup/fuzz.sh) and the replay
// test of the normal build (tests/reliability/test_fuzz_regressions.cpp), so
// a crash input is replayed through exactly the code that found it.
//
// Each function feeds the bytes to the public entry point a user calls and
// touches what it returns. A dfp::Error is the expected outcome of a bad
// input: it is caught and reported as `false`. Anything else — another
// exception, a crash, a sanitizer report, a hang — is a bug.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "model/config.h"

namespace dfp::fuzz {

// model/model_file.h: ModelFile::from_bytes.
bool model_file(const std::uint8_t* data, std::size_t size);
// model/io/readers.h: io::read_pth (buffer overload).
bool pth(const std::uint8_t* data, std::size_t size);
// model/io/readers.h: io::read_safetensors (buffer overload).
bool safetensors(const std::uint8_t* data, std::size_t size);
// model/config.h: parse_args_json.
bool args_json(const std::uint8_t* data, std::size_t size);
// model/fp_config.h: parse_fp_config (Flow Planner's .hydra/config.yaml on libyaml-cpp).
bool fp_config(const std::uint8_t* data, std::size_t size);
// model/io/readers.h: io::read_npz (buffer overload) within
// scene_read_limits(scene_config(dfp)), then a Scene built from it as
// Scene::from_npz does, validated against scene_config(dfp) and (dp).
bool npz_scene(const std::uint8_t* data, std::size_t size);
// include/dfp/dfp.h: a program of C API scene calls (entry_c_scene.cpp): sets of
// keys with shapes and values from the input, dfp_encode, dfp_plan with the
// input's sampler parameters, on a tiny DFP or DP model. True if a plan ran.
bool c_scene(const std::uint8_t* data, std::size_t size);

// The message of the dfp::Error the last call on this thread threw ("" if
// it accepted its input): the tests check each class input's exact error.
const std::string& last_error();
void set_last_error(const std::string& e);

// The read budget of the pth and safetensors targets (io::ReadLimits).
inline constexpr std::uint64_t kReadBudget = std::uint64_t(16) << 20;

// The small configuration the npz_scene target checks scenes against (the
// seeds in corpus/npz_scene/ are scenes of these sizes).
Config scene_config(Arch arch);

struct Target {
  const char* name;  // the folder under corpus/ and regressions/
  bool (*run)(const std::uint8_t*, std::size_t);
  std::size_t max_len;  // the -max_len tools/setup/fuzz.sh passes
};
// -max_len: above the seeds and above the sizes at which the bugs found by
// review showed (16-20 KB pickle and .npy bombs, JSON nested 10000 deep); the
// fuzzer starts short and grows inputs towards it (-len_control).
inline constexpr Target kTargets[] = {
    {"model_file", model_file, 256 * 1024},
    {"pth", pth, 64 * 1024},
    {"safetensors", safetensors, 64 * 1024},
    {"args_json", args_json, 32 * 1024},
    {"npz_scene", npz_scene, 64 * 1024},
    {"c_scene", c_scene, 4 * 1024},
    {"fp_config", fp_config, 32 * 1024},
};

}  // namespace dfp::fuzz
