// Scene::validate on hostile scenes: every bad value gets an error naming the
// key, the row/step and the value; the golden scenes and the worst case pass;
// a planner that refused a scene plans the next good one bit-identically to a
// fresh planner.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>

#include "tests/common/cases.h"

using namespace dfp;

namespace {

Config config_of(const std::string& name) { return read_args_json(test::data(name + "/args.json")); }

std::string error_of(const Scene& s, const Config& c) {
  try {
    s.validate(c);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

// `s` with key[flat] = v.
Scene with(const Scene& s, const std::string& key, std::size_t flat, float v) {
  const SceneArray* a = s.find(key);
  REQUIRE(a);
  REQUIRE(flat < a->data.size());
  std::vector<float> d = a->data;
  d[flat] = v;
  Scene out = s;
  out.set(key, d, a->shape);
  return out;
}

// Flat index of feature f of step t of row r in a [rows, steps, features] key.
std::size_t at3(const Config& c, const std::string& key, int r, int t, int f) {
  const auto shape = scene_shape(c, key);
  return (std::size_t(r) * std::size_t(shape[1]) + std::size_t(t)) * std::size_t(shape[2]) + std::size_t(f);
}

bool same_bits(const Plan& a, const Plan& b) {
  return a.ego_norm.size() == b.ego_norm.size() &&
         std::memcmp(a.ego_norm.data(), b.ego_norm.data(), a.ego_norm.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("the golden scenes and the worst case pass the new checks") {
  for (const char* name : {"dfp_small", "dp_small"}) {
    CAPTURE(name);
    const Config c = config_of(name);
    for (int i = 0; i < 4; ++i) {
      const std::string path = test::data(std::string(name) + "/scene_" + std::to_string(i) + ".npz");
      CHECK_NOTHROW(Scene::from_npz(path, c));  // from_npz validates
    }
    for (std::uint64_t seed : {1, 2, 3}) CHECK(error_of(Scene::worst_case(c, seed), c) == "no error");
  }
}

TEST_CASE("the existing messages are unchanged") {
  const Config c = config_of("dfp_small");
  const Scene good = Scene::worst_case(c);
  CHECK(error_of(with(good, "lanes", 37, std::nanf("")), c) ==
        "scene: key 'lanes' value nan at flat index 37 is not finite");
  CHECK(error_of(with(good, "route_lanes", 5, INFINITY), c) ==
        "scene: key 'route_lanes' value inf at flat index 5 is not finite");
  Scene wrong = good;
  wrong.set("static_objects", std::vector<float>(40, 0.0f), {4, 10});
  CHECK(error_of(wrong, c) == "scene: key 'static_objects' has shape [4, 10], expected [5, 10]");
  CHECK(error_of(Scene(), c) == "scene: missing key 'ego_current_state' (expected shape [10])");
}

TEST_CASE("headings far from unit length name the key, the row/step and the value") {
  const Config c = config_of("dfp_small");
  const Scene good = Scene::worst_case(c);
  // ego_current_state[2:4]
  CHECK(error_of(with(good, "ego_current_state", 2, 0.5f), c) ==
        "scene: ego_current_state: heading (cos, sin) = (0.5, 0) has length 0.5, expected 1 +- 0.1");
  // A valid agent step.
  {
    Scene s = with(good, "neighbor_agents_past", at3(c, "neighbor_agents_past", 3, 20, 2), 0.6f);
    s = with(s, "neighbor_agents_past", at3(c, "neighbor_agents_past", 3, 20, 3), 0.6f);
    CHECK(error_of(s, c) ==
          "scene: neighbor_agents_past[3][20]: heading (cos, sin) = (0.6, 0.6) has length 0.848528, expected 1 +- 0.1");
  }
  // An ego history row.
  CHECK(error_of(with(good, "ego_agent_past", 5 * 4 + 3, 1.0f), c) ==
        "scene: ego_agent_past[5]: heading (cos, sin) = (1, 1) has length 1.41421, expected 1 +- 0.1");
  // A static object: (0, 0) heading on an object with a position.
  CHECK(error_of(with(good, "static_objects", 1 * 10 + 2, 0.0f), c) ==
        "scene: static_objects[1]: heading (cos, sin) = (0, 0) has length 0, expected 1 +- 0.1");
  // Within the tolerance: accepted.
  CHECK(error_of(with(good, "ego_current_state", 2, 1.09f), c) == "no error");
  CHECK(error_of(with(good, "neighbor_agents_past", at3(c, "neighbor_agents_past", 0, 0, 2), 0.91f), c) == "no error");
}

TEST_CASE("padding is not checked; lane direction vectors are not headings") {
  const Config c = config_of("dfp_small");
  const Scene good = Scene::worst_case(c);
  // A padded agent step that keeps its type one-hot (MODEL.md section 2).
  {
    const SceneArray* a = good.find("neighbor_agents_past");
    std::vector<float> d = a->data;
    for (int f = 0; f < 8; ++f) d[at3(c, "neighbor_agents_past", 2, 0, f)] = 0.0f;
    Scene s = good;
    s.set("neighbor_agents_past", d, a->shape);
    CHECK(error_of(s, c) == "no error");
    // But a step with a size and no heading is not padding.
    d[at3(c, "neighbor_agents_past", 2, 0, 6)] = 2.0f;
    s.set("neighbor_agents_past", d, a->shape);
    CHECK(error_of(s, c) ==
          "scene: neighbor_agents_past[2][0]: heading (cos, sin) = (0, 0) has length 0, expected 1 +- 0.1");
  }
  // An all-zero static object and ego history row.
  {
    Scene s = good;
    s.set("static_objects", std::vector<float>(std::size_t(c.static_objects_num) * 10, 0.0f),
          {c.static_objects_num, 10});
    std::vector<float> past = good.find("ego_agent_past")->data;
    for (int f = 0; f < 4; ++f) past[std::size_t(f)] = 0.0f;
    s.set("ego_agent_past", past, {c.time_len, 4});
    CHECK(error_of(s, c) == "no error");
  }
  // Lanes' features 2, 3 are (x' - x, y' - y): any length.
  CHECK(error_of(with(good, "lanes", at3(c, "lanes", 0, 0, 2), 7.5f), c) == "no error");
  CHECK(error_of(with(good, "route_lanes", at3(c, "route_lanes", 1, 3, 2), 0.0f), c) == "no error");
}

TEST_CASE("positions absurdly far away name the key, the row/step and the value") {
  const Config c = config_of("dfp_small");
  const Scene good = Scene::worst_case(c);
  CHECK(error_of(with(good, "lanes", at3(c, "lanes", 2, 5, 0), 1500.0f), c) ==
        "scene: lanes[2][5]: position (x, y) = (1500, -3.5) is more than 1000 m from the ego");
  CHECK(error_of(with(good, "route_lanes", at3(c, "route_lanes", 0, 1, 1), -2000.0f), c) ==
        "scene: route_lanes[0][1]: position (x, y) = (-18, -2000) is more than 1000 m from the ego");
  CHECK(error_of(with(good, "neighbor_agents_past", at3(c, "neighbor_agents_past", 1, 7, 1), 1e6f), c).rfind(
            "scene: neighbor_agents_past[1][7]: position (x, y) = (", 0) == 0);
  CHECK(error_of(with(good, "static_objects", 0, -1000.5f), c).rfind("scene: static_objects[0]: position (x, y) = (-1000.5, ", 0) == 0);
  CHECK(error_of(with(good, "ego_current_state", 0, 1001.0f), c) ==
        "scene: ego_current_state: position (x, y) = (1001, 0) is more than 1000 m from the ego");
  CHECK(error_of(with(good, "ego_agent_past", 0, -4000.0f), c) ==
        "scene: ego_agent_past[0]: position (x, y) = (-4000, 0) is more than 1000 m from the ego");
  // 1000 m itself is allowed.
  CHECK(error_of(with(good, "lanes", at3(c, "lanes", 2, 5, 0), 1000.0f), c) == "no error");
}

TEST_CASE("any feature past 10000 names the key, the row/step and the feature; positions keep their message") {
  const Config c = config_of("dfp_small");
  const Scene good = Scene::worst_case(c);
  // fuzz_c_scene's finding (tests/fuzz/regressions/c_scene/plan_not_finite.bin):
  // a lane feature of -3e38 passed validation and the plan was NaN.
  CHECK(error_of(with(good, "lanes", 5, -3.07587e38f), c) ==
        "scene: lanes[0][0][5] = -3.07587e+38: expected |value| <= 10000 (no position, offset, speed, size or flag is "
        "larger)");
  CHECK(error_of(with(good, "neighbor_agents_past", at3(c, "neighbor_agents_past", 2, 4, 4), 2e4f), c) ==
        "scene: neighbor_agents_past[2][4][4] = 20000: expected |value| <= 10000 (no position, offset, speed, size or "
        "flag is larger)");
  CHECK(error_of(with(good, "ego_current_state", 6, -1e5f), c) ==
        "scene: ego_current_state[6] = -100000: expected |value| <= 10000 (no position, offset, speed, size or flag is "
        "larger)");
  CHECK(error_of(with(good, "lanes_speed_limit", 3, 1e30f), c) ==
        "scene: lanes_speed_limit[3][0] = 1e+30: expected |value| <= 10000 (no position, offset, speed, size or flag "
        "is larger)");
  // A far position is the position check's, whatever its size; 10000 itself passes.
  CHECK(error_of(with(good, "lanes", at3(c, "lanes", 2, 5, 0), 3e38f), c).rfind("scene: lanes[2][5]: position (x, y) = (3e+38, ", 0) ==
        0);
  CHECK(error_of(with(good, "lanes", at3(c, "lanes", 2, 5, 6), 10000.0f), c) == "no error");
}

TEST_CASE("lanes_has_speed_limit must be 0 or 1") {
  const Config c = config_of("dfp_small");
  const Scene good = Scene::worst_case(c);
  CHECK(error_of(with(good, "lanes_has_speed_limit", 7, 0.5f), c) ==
        "scene: lanes_has_speed_limit[7][0] = 0.5, expected 0 or 1");
  CHECK(error_of(with(good, "lanes_has_speed_limit", 0, 2.0f), c) ==
        "scene: lanes_has_speed_limit[0][0] = 2, expected 0 or 1");
  CHECK(error_of(with(good, "lanes_has_speed_limit", 39, -1.0f), c) ==
        "scene: lanes_has_speed_limit[39][0] = -1, expected 0 or 1");
}

TEST_CASE("DP scenes: the same checks, no ego_agent_past") {
  const Config c = config_of("dp_small");
  const Scene good = Scene::from_npz(test::data("dp_small/scene_1.npz"), c);
  CHECK(error_of(good, c) == "no error");
  CHECK(error_of(with(good, "ego_current_state", 3, 0.9f), c) ==
        "scene: ego_current_state: heading (cos, sin) = (1, 0.9) has length 1.34536, expected 1 +- 0.1");
}

TEST_CASE("a planner that refused a bad scene plans the next good one as a fresh planner does") {
  for (const char* name : {"dfp_small", "dp_small"}) {
    CAPTURE(name);
    auto model = test::load_case(name);
    const Config& c = model->config();
    const Scene good = Scene::from_npz(test::data(std::string(name) + "/scene_0.npz"), c);
    PlanOptions o;
    o.seed = 11;
    Planner fresh(model);
    const Plan want = fresh.plan(good, o);

    Planner p(model);
    // A good plan of another scene first, so that the planner holds state.
    (void)p.plan(Scene::worst_case(c), o);
    std::vector<Scene> bad;
    bad.push_back(with(good, "ego_current_state", 2, 0.2f));                                  // heading
    bad.push_back(with(good, "lanes", at3(c, "lanes", 0, 0, 1), 5000.0f));                   // position
    bad.push_back(with(good, "lanes_has_speed_limit", 3, 0.25f));                            // flag
    bad.push_back(with(good, "neighbor_agents_past", 17, std::nanf("")));                   // NaN
    bad.push_back(with(good, "lanes", 5, -3e38f));                                           // huge feature
    Scene misshaped = good;
    misshaped.set("lanes_speed_limit", std::vector<float>(3, 0.0f), {3, 1});
    bad.push_back(misshaped);
    bad.push_back(Scene());                                                                  // missing keys
    for (const Scene& s : bad) {
      CHECK_THROWS_AS(p.plan(s, o), Error);
      CHECK_THROWS_AS(p.encode(s, o), Error);
    }
    const Plan got = p.plan(good, o);
    CHECK(same_bits(got, want));
    CHECK(got.ego.size() == want.ego.size());
  }
}
