// Models of legal but extreme sizes (issue 24): one that plans although its
// sizes are far from the published ones (a DFP of 2000 one-step chunks), and
// one whose planner buffers are refused by the constructor, naming the
// sizes, before any is allocated.
#include <doctest/doctest.h>

#include <cmath>
#include <functional>

#include "runtime/core/arena.h"
#include "tests/common/cases.h"
#include "tests/reliability/child.h"  // DFP_TEST_ASAN

using namespace dfp;

namespace {

std::shared_ptr<const Model> random_model(Config c, std::uint64_t seed) {
  set_default_normalizers(c);
  c.validate();
  const auto bytes = build_model_file(c, random_weights(c, seed), "test_planner_sizes");
  return Model::from_bytes(bytes.data(), bytes.size(), "random.dfp");
}

Config tiny(Arch arch) {
  Config c;
  c.arch = arch;
  c.hidden_dim = 16, c.num_heads = 2, c.encoder_depth = 1, c.decoder_depth = 1;
  c.agent_num = 4, c.static_objects_num = 2, c.lane_num = 4, c.route_num = 2;
  if (arch == Arch::dp) c.predicted_neighbor_num = 3;
  return c;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

PlannerOptions unpinned(int threads) {
  PlannerOptions o;
  o.threads = threads;
  o.pin = false;
  return o;
}

}  // namespace

TEST_CASE("a DFP model of 2000 one-step chunks (--future_len 2000 --chunk_len 1) plans every point") {
  // Issues 11, 12 and 24: every plan of such a model failed with "internal:
  // mlp hidden buffer too small" while the executor (before 7b24e38) ran the
  // encoder's MLPs in the denoiser's hidden buffer or one scratch buffer,
  // sized from other dimensions. At 0fbe6ba it planned already; the item
  // MLPs' hidden buffers are now sized from their ops and checked by name.
  Config c = tiny(Arch::dfp);
  c.future_len = 2000, c.chunk_len = 1, c.chunk_stride = 1;
  const auto model = random_model(c, 11);
  REQUIRE(model->config().dfp_tokens() == 20 + 1 + 2000);
  for (int threads : {1, 2}) {
    Planner planner(model, unpinned(threads));
    PlanOptions o;
    o.steps = 2;
    const Plan p = planner.plan(Scene::worst_case(model->config()), o);
    REQUIRE(p.ego.size() == 2000);
    for (const TrajectoryPoint& q : p.ego) REQUIRE((std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.heading)));
    CHECK(p.ego.back().t == doctest::Approx(200.0));
  }
}

TEST_CASE("a DP model whose planner buffers exceed the limit is refused before they are allocated, naming the sizes") {
  // 1024 agents, neighbours, static objects and lanes over 4096 steps: the
  // constructor touched 2.26 GiB before failing with "out of memory:
  // 2147483648 bytes" (issue 24), naming neither the model nor the buffers.
  // Now it adds the buffers up first and refuses them (810 MiB here) against
  // PlannerOptions::max_buffer_bytes (512 MiB by default) before allocating.
  Config c = tiny(Arch::dp);
  c.agent_num = 1024, c.time_len = 64, c.predicted_neighbor_num = 1024, c.lane_num = 1024, c.lane_len = 64;
  c.static_objects_num = 1024, c.future_len = 4096;
  const auto model = random_model(c, 5);
  CHECK(error_of([&] { Planner p(model, unpinned(2)); }) ==
        "planner: dp model dp-D16-H2-E1-L1-A1024x64-S1024-M1024x64-R2x20-F4096-P1025 (hidden_dim 16, agent_num 1024 x "
        "time_len 64, static_objects_num 1024, lane_num 1024 x lane_len 64, route_num 2 x route_len 20, future_len "
        "4096, predicted_neighbor_num 1024; 2 threads, max_steps 20) needs 809.7 MiB of buffers (849072384 bytes; the "
        "largest: 'stitched trajectory' 67239936 bytes, 'denoiser input' 67190800 bytes, 'denoiser output' 67190800 "
        "bytes): more than the limit of 536870912 bytes (PlannerOptions::max_buffer_bytes)");
}

TEST_CASE("planner buffers: the golden sizes fit the default limit; a lower limit names the model and the buffers") {
  const auto model = test::load_case("dfp_small");
  { Planner fits(model, unpinned(2)); }
  PlannerOptions o = unpinned(2);
  o.max_buffer_bytes = std::size_t(1) << 20;
  CHECK(error_of([&] { Planner p(model, o); }) ==
        "planner: dfp model dfp-D128-H4-E2-L2-A16x21-S5-M40x20-R10x20-F80-h20-c20-s20 (hidden_dim 128, agent_num 16 x "
        "time_len 21, static_objects_num 5, lane_num 40 x lane_len 20, route_num 10 x route_len 20, future_len 80, "
        "history_len 20, chunk_len 20, chunk_stride 20; 2 threads, max_steps 20) needs 1.7 MiB of buffers (1744448 "
        "bytes; the largest: 'modulation tables' 405504 bytes, 'fusion mlp hidden' 124928 bytes, 'mixer item scratch' "
        "118784 bytes): more than the limit of 1048576 bytes (PlannerOptions::max_buffer_bytes)");
}

TEST_CASE("an arena that cannot be allocated names its owner, the total and the largest buffers") {
  // 2^55 floats (128 PiB) no allocator gives: the error names what needed it
  // (ASan aborts on such a request instead of returning NULL).
#ifndef DFP_TEST_ASAN
  Arena arena;
  Buf small, huge;
  arena.reserve(small, 16, "small buffer");
  arena.reserve(huge, std::size_t(1) << 55, "huge buffer");
  CHECK(arena.planned_bytes("test arena") == (std::size_t(1) << 57) + 64);
  CHECK(error_of([&] { arena.commit("planner: dfp model X (sizes)"); }) ==
        "planner: dfp model X (sizes): cannot allocate its buffers, 144115188075855936 bytes in one arena (out of "
        "memory; the largest: 'huge buffer' 144115188075855872 bytes, 'small buffer' 64 bytes)");
#endif
  // A size whose sum overflows is refused before anything is added up.
  Arena wraps;
  Buf w;
  wraps.reserve(w, SIZE_MAX / 2, "wrapping buffer");
  CHECK(error_of([&] { (void)wraps.planned_bytes("test arena"); }) ==
        "test arena: buffer 'wrapping buffer' of " + std::to_string(SIZE_MAX / 2) +
            " floats makes the arena's size overflow");
}
