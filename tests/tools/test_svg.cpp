// The SVG writer: well-formed XML with the elements asked for, escaped text,
// locale-free numbers; and the two pictures the tools draw.
#include <doctest/doctest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "tests/tools/xml_check.h"
#include "tools/common/svg.h"
#include "tools/dfp-bench/bench_lib.h"

using dfp::test::check_xml;

TEST_CASE("svg: escape") {
  CHECK(dfp::svg::escape("a < b & \"c\" 'd' >") == "a &lt; b &amp; &quot;c&quot; &apos;d&apos; &gt;");
  CHECK(dfp::svg::escape(std::string("x\x01y")) == "x?y");
  CHECK(dfp::svg::escape("plain") == "plain");
}

TEST_CASE("svg: a document is well-formed with the expected elements") {
  dfp::svg::Document d(400, 300);
  d.title("t <&> \"quoted\"");
  d.begin_group("g1");
  d.rect(1, 2, 3, 4, {"black", "red", 1});
  d.box(100, 100, 40, 20, 30, {"black", "blue"});
  d.polyline({{0, 0}, {10, 10}, {20, 5}}, {"green", "none", 2, 0.5, "4 2"});
  d.polyline({{0.126, -0.04}}, {"green"});
  d.end_group();
  d.begin_clipped_group("clipped", 0, 0, 50, 50);
  d.line(0, 0, 100, 100, {"#123456"});
  d.circle(5, 5, 2, {"none", "black"});
  d.polygon({{0, 0}, {1, 0}, {0, 1}}, {"none", "gray"});
  d.text(10, 20, "latency < 5 ms & \"p99\"", 12, "middle");
  // left open: str() closes it
  const std::string s = d.str();
  const auto r = check_xml(s);
  INFO(r.error);
  REQUIRE(r.ok);
  CHECK(r.root == "svg");
  CHECK(r.count.at("rect") == 1 + 2 + 1);  // background, rect, box, the clip rectangle
  CHECK(r.count.at("polyline") == 2);
  CHECK(r.count.at("line") == 1);
  CHECK(r.count.at("circle") == 1);
  CHECK(r.count.at("polygon") == 1);
  CHECK(r.count.at("text") == 1);
  CHECK(r.count.at("g") == 2);
  CHECK(r.count.at("clipPath") == 1);
  CHECK(r.count.at("title") == 1);
  CHECK(s.find("xmlns=\"http://www.w3.org/2000/svg\"") != std::string::npos);
  CHECK(s.find("latency &lt; 5 ms &amp; &quot;p99&quot;") != std::string::npos);
  CHECK(s.find("points=\"0.1,0\"") != std::string::npos);  // one decimal, no "-0"
  CHECK(s.find("stroke-dasharray=\"4 2\"") != std::string::npos);
  CHECK(s.find("rotate(-30)") != std::string::npos);          // counter-clockwise on screen
}

TEST_CASE("svg: the checker rejects what is not well-formed") {
  CHECK_FALSE(check_xml("<svg><g></svg>").ok);
  CHECK_FALSE(check_xml("<svg><text>a & b</text></svg>").ok);
  CHECK_FALSE(check_xml("<svg><rect x=1/></svg>").ok);
  CHECK_FALSE(check_xml("<svg></svg><svg></svg>").ok);
  CHECK(check_xml("<svg><rect x=\"1\"/><text>a &amp; b</text></svg>").ok);
}

TEST_CASE("svg: ticks are round and cover the range") {
  const auto t = dfp::svg::ticks(0.03, 0.97, 5);
  REQUIRE(t.size() >= 4);
  CHECK(t.front() >= 0.03);
  CHECK(t.back() <= 0.97);
  CHECK(t[1] - t[0] == doctest::Approx(0.2));
  CHECK(dfp::svg::ticks(1, 1).empty());
}

TEST_CASE("svg: the latency picture has one panel per phase and a line per run") {
  dfp::bench::Report r;
  r.meta.signature = "dfp-test";
  r.meta.commit = "abc<def>";
  for (const char* scene : {"worst-case", "typical & busy"}) {
    dfp::bench::SceneRun s;
    s.name = scene;
    for (const char* p : dfp::bench::kPhases) s.phases.push_back({p, {1.0, 2.0, 3.0, 2.5, 1.5}});
    r.scenes.push_back(s);
  }
  const std::size_t phases = std::size(dfp::bench::kPhases);
  const auto one = check_xml(dfp::bench::latency_svg(r));
  INFO(one.error);
  REQUIRE(one.ok);
  CHECK(one.count.at("polyline") == int(2 * phases));
  CHECK(one.count.at("g") == int(phases));
  dfp::bench::Report base = r;
  const auto both = check_xml(dfp::bench::latency_svg(r, &base));
  INFO(both.error);
  REQUIRE(both.ok);
  CHECK(both.count.at("polyline") == int(4 * phases));
}

namespace {

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace

// Written by the tools_cli test (CTest runs it first: fixture dfp_tool_pictures)
// with the tiny model: 4 agents, 5 static objects, 6 lanes, 2 route lanes,
// all valid in the worst-case scene.
TEST_CASE("svg: dfp-plan --svg --branches draws every scene element and three plans") {
  const std::string s = slurp(DFP_TOOLS_TEST_DIR "/pictures/plan.svg");
  REQUIRE_MESSAGE(!s.empty(), "run the tools_cli test first (ctest does)");
  const auto r = check_xml(s);
  INFO(r.error);
  REQUIRE(r.ok);
  // Polylines: 6 lanes x (centre + 2 boundaries), 2 route lanes, 4 agent pasts,
  // the ego history, 3 plans.
  CHECK(r.count.at("polyline") == 6 * 3 + 2 + 4 + 1 + 3);
  // Rects: background, plot frame, clip rectangle, 5 static objects, 4 agents,
  // the ego, the legend box and its 3 box swatches.
  CHECK(r.count.at("rect") == 3 + 5 + 4 + 1 + 1 + 3);
  CHECK(s.find("unguided branch (w = 0)") != std::string::npos);
  CHECK(s.find("guided branch (w = 1)") != std::string::npos);
  const auto one = check_xml(slurp(DFP_TOOLS_TEST_DIR "/pictures/plan-single.svg"));
  REQUIRE(one.ok);
  CHECK(one.count.at("polyline") == 6 * 3 + 2 + 4 + 1 + 1);
}

TEST_CASE("svg: dfp-bench --svg, alone and with --compare") {
  const std::size_t phases = std::size(dfp::bench::kPhases);
  const auto one = check_xml(slurp(DFP_TOOLS_TEST_DIR "/pictures/latency.svg"));
  INFO(one.error);
  REQUIRE(one.ok);
  CHECK(one.count.at("polyline") == int(phases));
  const auto both = check_xml(slurp(DFP_TOOLS_TEST_DIR "/pictures/latency-compare.svg"));
  INFO(both.error);
  REQUIRE(both.ok);
  CHECK(both.count.at("polyline") == int(2 * phases));
}
