// Model files whose statistics or sampler defaults would plan NaN (or
// meaningless) trajectories without an error are refused at load.
#include <doctest/doctest.h>

#include <cmath>

#include "schema/dfp_model_generated.h"
#include "tests/common/cases.h"

using namespace dfp;

namespace {

template <class F>
std::string load_error(F&& mutate) {
  static const auto good = test::export_case("dfp_small");
  auto b = good;
  mutate(fb::GetMutableModel(b.data()));
  try {
    ModelFile::from_bytes(b.data(), b.size(), "m.dfp");
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("non-finite or out-of-range sampler defaults are refused") {
  CHECK(load_error([](fb::Model*) {}) == "no error");
  CHECK(load_error([](fb::Model* m) { m->mutable_sampler()->mutate_t_0(NAN); }) ==
        "m.dfp: sampler: t_0 = nan, t_max = 1.000000: expected 0 < t_0 < t_max <= 1 (DPM-Solver's times)");
  CHECK(load_error([](fb::Model* m) { m->mutable_sampler()->mutate_t_max(0); }) ==
        "m.dfp: sampler: t_0 = 0.001000, t_max = 0.000000: expected 0 < t_0 < t_max <= 1 (DPM-Solver's times)");
  CHECK(load_error([](fb::Model* m) { m->mutable_sampler()->mutate_t_max(5); }) ==
        "m.dfp: sampler: t_0 = 0.001000, t_max = 5.000000: expected 0 < t_0 < t_max <= 1 (DPM-Solver's times)");
  CHECK(load_error([](fb::Model* m) { m->mutable_sampler()->mutate_cfg_weight(NAN); }) ==
        "m.dfp: sampler: cfg_weight = nan, history_anneal_beta = 2.000000: expected finite numbers");
  CHECK(load_error([](fb::Model* m) { m->mutable_sampler()->mutate_history_anneal_beta(INFINITY); }) ==
        "m.dfp: sampler: cfg_weight = 0.200000, history_anneal_beta = inf: expected finite numbers");
  CHECK(load_error([](fb::Model* m) { m->mutable_sampler()->mutate_init_noise_std(-1); }) ==
        "m.dfp: sampler: init_noise_std = -1.000000: expected a finite number >= 0");
}

TEST_CASE("non-finite normaliser statistics are refused") {
  CHECK(load_error([](fb::Model* m) { m->mutable_state_normalizer()->GetMutableObject(0)->mutable_mean()->Mutate(0, NAN); }) ==
        "m.dfp: state_normalizer[0].mean: expected finite values, got nan");
  CHECK(load_error([](fb::Model* m) {
          m->mutable_observation_normalizer()->GetMutableObject(0)->mutable_std()->Mutate(1, INFINITY);
        }).rfind("m.dfp: observation_normalizer.", 0) == 0);
}
