// dfp-plan: plans one scene with a model file and prints, or writes as JSON
// or CSV, the trajectory; --dump writes the intermediate tensors for parity
// debugging; --repeat N times N plans and prints a latency summary; --svg
// draws the scene and the plan (--branches: also both CFG branches alone).
#include <algorithm>
#include <charconv>
#include <cstring>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include <dfp/error.h>
#include "model/io/readers.h"
#include "runtime/core/input_checks.h"
#include <dfp/planner.h>
#include "runtime/core/team.h"
#include "tools/common/cli.h"
#include "tools/common/plan_json.h"
#include "tools/common/stats.h"
#include "tools/common/svg.h"

namespace {

const char* kUsage = R"(usage: dfp-plan --model model.dfp [--scene scene.npz | --worst-case] [options]
  --json out.json     write the plan as JSON ("-": to stdout, the text then goes to stderr):
                      {"trajectory": [{"t", "x", "y", "heading"}, ...], "units", "sampler",
                       "signature", "timing_ms", ...; DP: "neighbors": [{"agent_slot", "trajectory"}]}
  --csv out.csv       write rows t,x,y,heading (DP: agent_slot,t,x,y,heading; -1 = the ego)
  --seed S            seed of the noise generator (default 0)
  --w W --beta B --steps K --sigma-init S   override the model's sampler defaults
  --noise tape.npz    use a noise tape (DFP: x_T, eps_u, eps_g; DP: eps; Flow Planner: x_init) instead of the generator
  --dump out.npz      write C, r and every denoiser call's inputs and outputs
  --threads T         planner threads (default 2)
  --repeat N          plan N times and print latency percentiles
  --quiet             print no trajectory
  --svg plan.svg      draw the scene (lanes, route, agents, static objects, ego history) and the plan
  --branches          with --svg: also the unguided (w=0) and guided (w=1) plans, same seed
  --candidates K      plan K candidates from one encoding (seeds S .. S+K-1; not with --noise): the JSON
                      gets "candidates": [{"index", "seed", "trajectory"}] and "chosen" (0), the SVG draws them
                      thin; the trajectory printed and written is candidate 0's (seed S)
  --guide SPEC        a guidance of the plan (repeatable, run in order; docs/guidance.md):
                      stop:decel=A, centerline:weight=W, start:distance=D[,standstill=S]; each takes last=0|1.
                      The JSON gets "guidance": [{"name", "triggered", "calls", "spec"}]; the SVG draws the
                      plan without guidance under the guided one
Numbers are written in their shortest form that reads back as the same float.
DFP_ISA=<path> forces an ISA path (a name this CPU lacks is refused with the list of those it has).
)";

std::vector<float> take(const dfp::io::TensorMap& m, const std::string& file, const char* key) {
  auto it = m.find(key);
  if (it == m.end()) throw dfp::Error(file + ": missing noise key '" + key + "'");
  return it->second.to_f32();
}

dfp::io::RawTensor raw(const std::vector<float>& v, std::vector<std::int64_t> shape) {
  dfp::io::RawTensor t;
  t.dtype = dfp::io::DType::f32;
  t.shape = std::move(shape);
  t.bytes.resize(v.size() * 4);
  std::memcpy(t.bytes.data(), v.data(), t.bytes.size());
  return t;
}

dfp::io::RawTensor stack(const std::vector<std::vector<float>>& rows, std::vector<std::int64_t> inner) {
  std::vector<float> all;
  for (const auto& r : rows) all.insert(all.end(), r.begin(), r.end());
  inner.insert(inner.begin(), std::int64_t(rows.size()));
  return raw(all, inner);
}

// The plan document and its numbers: tools/common/plan_json.h (dfp-batch writes the same).
using dfp::tools::plan_document;
using dfp::tools::shortest;

void log_to_stderr(dfp::LogLevel level, const char* message, void*) {
  std::fprintf(stderr, "dfp-plan: %s%s\n", level == dfp::LogLevel::warning ? "warning: " : "", message);
}

// ---- the picture (--svg) ---------------------------------------------------
//
// The scene in the ego frame (x forward to the right, y left upwards, metres
// on both axes at one scale): lanes with their boundaries, route lanes under
// them, agents as oriented boxes (w, l = features 6, 7) with their past,
// static objects as boxes (w, l = features 4, 5), the ego history, and the
// plan; with --branches also the unguided (w = 0) and guided (w = 1) plans.

using Pts = std::vector<std::pair<double, double>>;

struct Curve {
  std::string label, colour;  // an empty label: drawn, not in the legend (the candidates after the first)
  const std::vector<dfp::TrajectoryPoint>* points;
};

// Rows [n][row_len] of `key` (C order), or nullptr when absent.
const float* rows(const dfp::Scene& s, const char* key, std::size_t min_size) {
  const dfp::SceneArray* a = s.find(key);
  return a && a->data.size() >= min_size ? a->data.data() : nullptr;
}

bool nonzero(const float* f, int n) {
  for (int i = 0; i < n; ++i)
    if (f[i] != 0) return true;
  return false;
}

void write_plan_svg(const std::string& path, const dfp::Config& c, const dfp::Scene& scene,
                    const std::vector<Curve>& plans, const std::vector<std::vector<dfp::TrajectoryPoint>>& neighbors,
                    const std::string& caption) {
  namespace svg = dfp::svg;
  const int T = c.time_len;
  const float* ego_past = c.arch == dfp::Arch::dfp ? rows(scene, "ego_agent_past", std::size_t(T) * 4) : nullptr;
  const dfp::SceneArray* ep = scene.find("ego_agent_past");
  const int ego_w = ep && ep->shape.size() == 2 ? int(ep->shape[1]) : 4;
  const float* agents = rows(scene, "neighbor_agents_past", std::size_t(c.agent_num) * T * dfp::kAgentFeatures);
  const float* statics = rows(scene, "static_objects", std::size_t(c.static_objects_num) * dfp::kStaticFeatures);
  const float* lanes = rows(scene, "lanes", std::size_t(c.lane_num) * c.lane_len * dfp::kLaneFeatures);
  const float* route = rows(scene, "route_lanes", std::size_t(c.route_num) * c.route_len * dfp::kLaneFeatures);
  const float* ego_now = rows(scene, "ego_current_state", 4);

  // What the view must show and the legend should not hide: the plans, the
  // ego history and the agents' current positions; fn(x, y) for each.
  auto key_points = [&](auto&& fn) {
    for (const auto& p : plans)
      for (const auto& q : *p.points) fn(q.x, q.y);
    if (ego_past)
      for (int t = 0; t < T; ++t) fn(ego_past[t * ego_w], ego_past[t * ego_w + 1]);
    if (agents)
      for (int a = 0; a < c.agent_num; ++a) {
        const float* now = agents + (std::size_t(a) * T + (T - 1)) * dfp::kAgentFeatures;
        if (nonzero(now, dfp::kAgentFeatures)) fn(now[0], now[1]);
      }
  };
  // The view: the key points plus a margin.
  double x0 = -10, x1 = 10, y0 = -10, y1 = 10;
  key_points([&](double x, double y) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  });
  // Keep it readable when a random model plans far away: at most 300 m across.
  x0 = std::max(x0, -150.0), x1 = std::min(x1, 150.0), y0 = std::max(y0, -150.0), y1 = std::min(y1, 150.0);
  x0 -= 10, x1 += 10, y0 -= 10, y1 += 10;
  const double W = 900, plot_h_max = 640;
  svg::Frame f;
  f.left = 10, f.top = 50, f.width = W - 20;
  f.height = std::clamp(f.width * (y1 - y0) / (x1 - x0), 240.0, plot_h_max);
  // One scale for both axes: widen the data rectangle to the pixel aspect.
  const double want = (x1 - x0) / f.width * f.height, cy = (y0 + y1) / 2;
  if (want > y1 - y0)
    y0 = cy - want / 2, y1 = cy + want / 2;
  else {
    const double wx = (y1 - y0) / f.height * f.width, cx = (x0 + x1) / 2;
    x0 = cx - wx / 2, x1 = cx + wx / 2;
  }
  f.x0 = x0, f.x1 = x1, f.y0 = y0, f.y1 = y1;
  const double s = f.sx();

  svg::Document doc(W, f.top + f.height + 40);
  doc.title("dfp-plan: " + c.signature());
  doc.text(14, 20, "dfp-plan: scene and plan in the ego frame (x forward, y left; metres)", 14);
  doc.text(14, 38, caption, 11);
  doc.rect(f.left, f.top, f.width, f.height, {"#bbb", "#fcfcfc", 1});
  // Metre grid every 10 or 20 m.
  for (double t : svg::ticks(x0, x1, 10)) {
    doc.line(f.px(t), f.top, f.px(t), f.top + f.height, {"#eee", "none", 1});
    doc.text(f.px(t), f.top + f.height + 13, std::to_string(int(std::lround(t))), 9, "middle", "#888");
  }
  for (double t : svg::ticks(y0, y1, 6)) doc.line(f.left, f.py(t), f.left + f.width, f.py(t), {"#eee", "none", 1});

  doc.begin_clipped_group("scene", f.left, f.top, f.width, f.height);
  auto lane_set = [&](const float* L, int n, int len, const std::string& id, const svg::Style& centre,
                      bool boundaries) {
    if (!L) return;
    doc.begin_group(id);
    for (int i = 0; i < n; ++i) {
      Pts mid, left, right;
      for (int k = 0; k < len; ++k) {
        const float* p = L + (std::size_t(i) * len + k) * dfp::kLaneFeatures;
        if (!nonzero(p, 8)) continue;
        mid.push_back({f.px(p[0]), f.py(p[1])});
        left.push_back({f.px(p[0] + p[4]), f.py(p[1] + p[5])});
        right.push_back({f.px(p[0] + p[6]), f.py(p[1] + p[7])});
      }
      if (mid.size() < 2) continue;
      if (boundaries) {
        doc.polyline(left, {"#c8c8c8", "none", 1});
        doc.polyline(right, {"#c8c8c8", "none", 1});
      }
      doc.polyline(mid, centre);
    }
    doc.end_group();
  };
  lane_set(route, c.route_num, c.route_len, "route", {"#b5e3b5", "none", std::max(3.0, 3.5 * s), 0.8}, false);
  lane_set(lanes, c.lane_num, c.lane_len, "lanes", {"#9a9a9a", "none", 1, -1, "6 4"}, true);

  if (statics) {
    doc.begin_group("static-objects");
    for (int i = 0; i < c.static_objects_num; ++i) {
      const float* o = statics + std::size_t(i) * dfp::kStaticFeatures;
      if (!nonzero(o, dfp::kStaticFeatures)) continue;
      const double h = std::atan2(o[3], o[2]) * 180 / M_PI;
      doc.box(f.px(o[0]), f.py(o[1]), std::max(0.5, double(o[5])) * s, std::max(0.5, double(o[4])) * s, h,
              {"#7f5f3f", "#d9c6a5", 1});
    }
    doc.end_group();
  }
  if (agents) {
    doc.begin_group("agents");
    for (int a = 0; a < c.agent_num; ++a) {
      const float* track = agents + std::size_t(a) * T * dfp::kAgentFeatures;
      Pts past;
      for (int t = 0; t < T; ++t) {
        const float* p = track + std::size_t(t) * dfp::kAgentFeatures;
        if (nonzero(p, dfp::kAgentFeatures)) past.push_back({f.px(p[0]), f.py(p[1])});
      }
      const float* now = track + std::size_t(T - 1) * dfp::kAgentFeatures;
      if (past.size() >= 2) doc.polyline(past, {"#6a8caf", "none", 1.2});
      if (!nonzero(now, dfp::kAgentFeatures)) continue;
      const double h = std::atan2(now[3], now[2]) * 180 / M_PI;
      doc.box(f.px(now[0]), f.py(now[1]), std::max(0.5, double(now[7])) * s, std::max(0.5, double(now[6])) * s, h,
              {"#2f5d8a", "#a9c4e0", 1});
    }
    for (const auto& n : neighbors) {  // DP's predicted neighbour futures
      Pts p;
      for (const auto& q : n) p.push_back({f.px(q.x), f.py(q.y)});
      if (p.size() >= 2) doc.polyline(p, {"#2f5d8a", "none", 1, 0.8, "3 2"});
    }
    doc.end_group();
  }

  doc.begin_group("ego");
  if (ego_past) {
    Pts hist;
    for (int t = 0; t < T; ++t) {
      const float* p = ego_past + std::size_t(t) * ego_w;
      if (nonzero(p, 4)) hist.push_back({f.px(p[0]), f.py(p[1])});
    }
    if (hist.size() >= 2) doc.polyline(hist, {"#444", "none", 2.5});
  }
  // The scene carries no ego size: a nominal 4.8 m x 2.0 m car.
  const double ex = ego_now ? ego_now[0] : 0, ey = ego_now ? ego_now[1] : 0;
  const double eh = ego_now ? std::atan2(ego_now[3], ego_now[2]) * 180 / M_PI : 0;
  doc.box(f.px(ex), f.py(ey), 4.8 * s, 2.0 * s, eh, {"#222", "#f2c14e", 1.5});
  doc.end_group();

  doc.begin_group("plans");
  // The plan wide and first, the branches thin over it: they often lie almost on it.
  for (const auto& p : plans) {
    Pts pts = {{f.px(ex), f.py(ey)}};
    for (const auto& q : *p.points) pts.push_back({f.px(q.x), f.py(q.y)});
    doc.polyline(pts, {p.colour, "none", !p.label.empty() && p.label.rfind("plan", 0) == 0 ? 4.0 : 1.5});
  }
  doc.end_group();

  doc.end_group();  // scene

  // Legend inside the plot, in the corner that hides the fewest key points
  // (top right unless something is under it).
  struct Item {
    std::string label;
    svg::Style style;
    bool box;
  };
  std::vector<Item> items;
  for (const auto& p : plans)
    if (!p.label.empty()) items.push_back({p.label, {p.colour, "none", 3}, false});
  items.push_back({"ego history", {"#444", "none", 2.5}, false});
  items.push_back({"ego (nominal 4.8 x 2 m)", {"#222", "#f2c14e", 1}, true});
  if (agents) items.push_back({"agents and their past", {"#2f5d8a", "#a9c4e0", 1}, true});
  if (statics) items.push_back({"static objects", {"#7f5f3f", "#d9c6a5", 1}, true});
  if (lanes) items.push_back({"lane centres and boundaries", {"#9a9a9a", "none", 1, -1, "6 4"}, false});
  if (route) items.push_back({"route lanes", {"#b5e3b5", "none", 6}, false});
  const double lw = 220, lh = 18.0 * double(items.size()) + 10;
  double lx = f.left + f.width - lw - 8, ly = f.top + 8;
  std::size_t least = SIZE_MAX;
  for (const auto& [cx, cy] : {std::pair{f.left + f.width - lw - 8, f.top + 8}, std::pair{f.left + 8, f.top + 8},
                               std::pair{f.left + f.width - lw - 8, f.top + f.height - lh - 8},
                               std::pair{f.left + 8, f.top + f.height - lh - 8}}) {
    std::size_t hidden = 0;
    key_points([&](double x, double y) {
      const double px = f.px(x), py = f.py(y);
      hidden += px >= cx && px <= cx + lw && py >= cy && py <= cy + lh;
    });
    if (hidden < least) least = hidden, lx = cx, ly = cy;
  }
  doc.begin_group("legend");
  doc.rect(lx, ly, lw, lh, {"#bbb", "white", 1, 0.92});
  for (std::size_t i = 0; i < items.size(); ++i) {
    const double y = ly + 16 + 18.0 * double(i);
    if (items[i].box)
      doc.rect(lx + 10, y - 9, 24, 10, items[i].style);
    else
      doc.line(lx + 10, y - 4, lx + 34, y - 4, items[i].style);
    doc.text(lx + 42, y, items[i].label, 11);
  }
  doc.end_group();
  doc.save(path);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    dfp::cli::Args a(argc, argv, {"help", "worst-case", "quiet", "branches"});
    if (a.has("help") || argc == 1) {
      std::cout << kUsage;
      return a.has("help") ? 0 : 2;
    }
    a.only({"help", "model", "scene", "worst-case", "json", "csv", "seed", "w", "beta", "steps", "sigma-init",
            "noise", "dump", "threads", "repeat", "quiet", "svg", "branches", "guide", "candidates"});
    if (std::count_if(argv + 1, argv + argc, [](const char* s) { return std::strncmp(s, "--scene", 7) == 0; }) > 1)
      throw std::invalid_argument("--scene given more than once: dfp-plan plans one scene; dfp-batch plans many (docs/batch.md)");
    if (a.has("branches") && !a.has("svg")) throw std::invalid_argument("--branches needs --svg");
    if (!a.has("model")) throw std::invalid_argument("missing --model");
    dfp::set_log_handler(log_to_stderr);
    // With the JSON on stdout, every other line goes to stderr.
    const bool json_stdout = a.get("json") == "-";
    std::FILE* text = json_stdout ? stderr : stdout;
    auto model = dfp::Model::load(a.get("model"));
    const dfp::Config& c = model->config();
    dfp::Scene scene;
    if (a.has("scene"))
      scene = dfp::Scene::from_npz(a.get("scene"), c);
    else if (a.has("worst-case"))
      scene = dfp::Scene::worst_case(c);
    else
      throw std::invalid_argument("missing --scene scene.npz (or --worst-case)");

    dfp::PlannerOptions po;
    po.threads = int(a.integer("threads", 2, 1, 64));
    if (const std::size_t cpus = dfp::allowed_cpus().size(); std::size_t(po.threads) > cpus)
      std::fprintf(stderr,
                   "dfp-plan: warning: --threads %d is more than the %zu CPUs this process may use: threads will "
                   "share CPUs and the latency suffers\n",
                   po.threads, cpus);
    if (c.arch == dfp::Arch::fp && a.has("beta"))
      std::fprintf(stderr, "dfp-plan: warning: --beta does not apply to a Flow Planner model (no history annealing): ignored\n");
    if (c.arch == dfp::Arch::dp)
      for (const char* flag : {"w", "beta"})
        if (a.has(flag))
          std::fprintf(stderr,
                       "dfp-plan: warning: --%s does not apply to a DP model (DP samples without classifier-free "
                       "guidance or history annealing): ignored\n",
                       flag);
    dfp::PlanOptions opt;
    opt.seed = std::uint64_t(a.integer("seed", 0, 0, dfp::cli::kMaxSeed));
    if (a.has("w")) opt.cfg_weight = float(a.number("w", 0, -dfp::cli::kFloatMax, dfp::cli::kFloatMax));
    if (a.has("beta")) opt.history_anneal_beta = float(a.number("beta", 0, -dfp::cli::kFloatMax, dfp::cli::kFloatMax));
    if (a.has("sigma-init")) opt.init_noise_std = float(a.number("sigma-init", 0, 0, dfp::cli::kFloatMax));
    if (a.has("steps")) opt.steps = int(a.integer("steps", 10, 1, 1000));
    po.max_steps = std::max(opt.steps.value_or(0), 0);  // the caches sized for --steps (0: the default)
    // --candidates K: K plans from one encoding, seeds S .. S+K-1; candidate 0 is the plan below.
    const int K = int(a.integer("candidates", 0, 1, dfp::kMaxCandidates));
    po.max_candidates = std::max(K, 1);  // their buffers made with the planner
    dfp::Planner planner(model, po);
    dfp::NoiseTape tape;
    if (a.has("noise")) {
      const std::string f = a.get("noise");
      auto m = dfp::io::read_npz(f);
      if (c.arch == dfp::Arch::fp) {
        tape.x_T = take(m, f, "x_init");  // Flow Planner's tape: x_init [K, L, 4], unscaled
      } else if (c.arch == dfp::Arch::dfp) {
        tape.x_T = take(m, f, "x_T");
        tape.eps_u = take(m, f, "eps_u");
        tape.eps_g = take(m, f, "eps_g");
      } else {
        tape.eps = take(m, f, "eps");
      }
      try {  // before planning, so that the error names the file
        dfp::check_noise_tape(c, opt.steps.value_or(c.sampler.steps), tape);
      } catch (const dfp::Error& e) {
        throw dfp::Error(f + ": " + e.what());
      }
      opt.noise = &tape;
    }
    // --guide: the built-ins, in order. A Flow Planner model reads no ego
    // key (from_npz skips it): the guidances take the .npz's ego_current_state.
    const std::vector<std::string> specs = a.values("guide");
    std::vector<std::unique_ptr<dfp::Guidance>> guides;
    for (const std::string& spec : specs) {
      try {
        guides.push_back(dfp::make_guidance(spec));
      } catch (const dfp::Error& e) {
        throw std::invalid_argument(std::string("option --guide: ") + e.what());
      }
      opt.guidance.push_back(guides.back().get());
    }
    if (!guides.empty() && c.arch == dfp::Arch::fp && a.has("scene")) {
      const dfp::io::TensorMap m = dfp::io::read_npz(a.get("scene"));
      if (auto it = m.find("ego_current_state"); it != m.end()) scene.set("ego_current_state", it->second.to_f32(), it->second.shape);
    }
    dfp::Trace trace;
    if (a.has("dump")) opt.trace = &trace;

    dfp::Plan plan;
    dfp::PhaseTimes times;
    opt.profile = &times;
    planner.plan(scene, opt, plan);
    opt.profile = nullptr;
    if (K > 0 && a.has("noise"))
      throw std::invalid_argument("--candidates draws its K noises from the generator (seeds S .. S+K-1): not with --noise");
    dfp::Candidates cands;
    if (K > 0) {
      dfp::PlanOptions co = opt;
      co.trace = nullptr;
      planner.plan_candidates(scene, K, co, cands);
    }

    const long repeat = a.integer("repeat", 0, 0, 10000000);
    if (repeat > 0) {
      dfp::PlanOptions timed = opt;
      timed.trace = nullptr;
      std::vector<double> ms;
      for (long i = 0; i < repeat; ++i) {
        auto t0 = std::chrono::steady_clock::now();
        planner.plan(scene, timed, plan);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      }
      const dfp::stats::Summary s = dfp::stats::summarize(ms);
      std::fprintf(text,
                   "latency over %ld plans (%d threads, %s path): min %.3f ms  p50 %.3f  p90 %.3f  p99 %.3f  max %.3f\n",
                   repeat, planner.threads(), planner.isa(), s.min, s.p50, s.p90, s.p99, s.max);
    }

    for (const dfp::GuidanceResult& g : plan.guidance)
      std::fprintf(text, "guidance %s: %s\n", g.name.c_str(),
                   g.triggered ? ("triggered at " + std::to_string(g.calls) + " of " + std::to_string(times.calls) +
                                  " evaluations").c_str()
                               : "not triggered");
    if (!a.has("quiet")) {
      std::fprintf(text, "%s plan, %zu points (t [s], x [m], y [m], heading [rad]):\n", dfp::arch_name(c.arch),
                   plan.ego.size());
      for (std::size_t i = 0; i < plan.ego.size(); i += (i + 10 < plan.ego.size() ? 10 : 1)) {
        const auto& p = plan.ego[i];
        std::fprintf(text, "  t %4.1f  x %9.3f  y %9.3f  heading %7.4f\n", double(p.t), double(p.x), double(p.y),
                     double(p.heading));
        if (i + 1 == plan.ego.size()) break;
        if (i + 10 >= plan.ego.size()) i = plan.ego.size() - 2;
      }
    }
    if (a.has("json")) {
      const std::string noise = a.has("noise") ? "tape " + a.get("noise") : "generator";
      nlohmann::json j = plan_document(c, planner, opt, noise, plan, times);
      for (std::size_t i = 0; i < specs.size(); ++i) j["guidance"][i]["spec"] = specs[i];
      if (K > 0) {
        j["candidates"] = nlohmann::json::array();
        for (int i = 0; i < K; ++i)
          j["candidates"].push_back({{"index", i},
                                     {"seed", opt.seed + std::uint64_t(i)},
                                     {"trajectory", dfp::tools::points_json(cands.plans[std::size_t(i)].ego)}});
        j["chosen"] = cands.chosen;
      }
      const std::string doc = j.dump(1);
      if (json_stdout) {
        std::cout << doc << "\n" << std::flush;
        if (!std::cout) throw dfp::Error("stdout: write failed");
      } else {
        std::ofstream f(a.get("json"));
        f << doc << "\n";
        if (!f) throw dfp::Error(a.get("json") + ": write failed");
      }
    }
    if (a.has("csv")) {
      std::ofstream f(a.get("csv"));
      auto row = [&f](const dfp::TrajectoryPoint& p) {
        f << shortest(p.t) << "," << shortest(p.x) << "," << shortest(p.y) << "," << shortest(p.heading) << "\n";
      };
      if (c.arch == dfp::Arch::dfp) {
        f << "t,x,y,heading\n";
        for (const auto& p : plan.ego) row(p);
      } else {
        // agent_slot: the neighbour's slot in neighbor_agents_past; -1 = the ego.
        f << "agent_slot,t,x,y,heading\n";
        for (const auto& p : plan.ego) f << -1 << ",", row(p);
        for (std::size_t n = 0; n < plan.neighbors.size(); ++n)
          for (const auto& p : plan.neighbors[n]) f << n << ",", row(p);
      }
      if (!f) throw dfp::Error(a.get("csv") + ": write failed");
    }
    if (a.has("svg")) {
      char wbuf[32];
      std::snprintf(wbuf, sizeof wbuf, "%g", double(opt.cfg_weight.value_or(c.sampler.cfg_weight)));
      std::vector<Curve> curves;
      dfp::Plan free;  // with --guide: the same plan without guidance, drawn under the guided one
      if (!specs.empty()) {
        dfp::PlanOptions b = opt;
        b.trace = nullptr;
        b.guidance.clear();
        planner.plan(scene, b, free);
        curves.push_back({std::string("plan without guidance (w = ") + wbuf + ")", "#f5a623", &free.ego});
        std::string list;
        for (const std::string& spec : specs) list += (list.empty() ? "" : ", ") + spec;
        curves.push_back({"plan guided: " + list, "#d62728", &plan.ego});
      } else {
        curves.push_back({std::string("plan (w = ") + wbuf + ")", "#d62728", &plan.ego});
      }
      for (int i = 0; i < K; ++i)
        curves.push_back({i == 0 ? std::to_string(K) + " candidates (seeds " + std::to_string(opt.seed) + " .. " +
                                       std::to_string(opt.seed + std::uint64_t(K - 1)) + ")"
                                 : std::string(),
                          "#9467bd", &cands.plans[std::size_t(i)].ego});
      dfp::Plan unguided, guided;
      if (a.has("branches")) {
        dfp::PlanOptions b = opt;
        b.trace = nullptr;
        b.cfg_weight = 0.0f;
        planner.plan(scene, b, unguided);
        b.cfg_weight = 1.0f;
        planner.plan(scene, b, guided);
        curves.push_back({"unguided branch (w = 0)", "#1f77b4", &unguided.ego});
        curves.push_back({"guided branch (w = 1)", "#2ca02c", &guided.ego});
      }
      const std::string caption = std::string(dfp::arch_name(c.arch)) + " " + c.signature() +
                                  (a.has("scene") ? ", scene " + a.get("scene") : std::string(", worst-case scene")) +
                                  (a.has("noise") ? ", noise tape " + std::filesystem::path(a.get("noise")).filename().string()
                                                  : ", seed " + std::to_string(opt.seed));
      write_plan_svg(a.get("svg"), c, scene, curves, plan.neighbors, caption);
    }
    if (a.has("dump")) {
      dfp::io::TensorMap m;
      const int D = c.hidden_dim, Nc = c.context_tokens(), N = c.denoiser_tokens(), tok = c.token_dim();
      m["C"] = raw(trace.C, {Nc, c.encoder_width()});
      m["r"] = raw(trace.r, {D});
      std::vector<float> inv(trace.token_invalid.begin(), trace.token_invalid.end());
      m["token_invalid"] = raw(inv, {Nc});
      std::vector<float> et(trace.eval_t.begin(), trace.eval_t.end());
      m["eval_t"] = raw(et, {std::int64_t(et.size())});
      const char* u = c.arch == dfp::Arch::dfp ? "evals_u_" : "evals_";
      if (!trace.u_X.empty()) {
        m[std::string(u) + "X"] = stack(trace.u_X, {N, tok});
        m[std::string(u) + "t"] = stack(trace.u_t, {std::int64_t(trace.u_t[0].size())});
        m[std::string(u) + "out"] = stack(trace.u_out, {N, tok});
      }
      if (!trace.g_X.empty()) {
        m["evals_g_X"] = stack(trace.g_X, {N, tok});
        m["evals_g_t"] = stack(trace.g_t, {N});
        m["evals_g_out"] = stack(trace.g_out, {N, tok});
      }
      m["evals_state"] = stack(trace.state, {std::int64_t(trace.state[0].size())});
      m["evals_x0_fused"] = stack(trace.x0_fused, {std::int64_t(trace.x0_fused[0].size())});
      m["traj_norm"] = raw(plan.ego_norm, {c.future_len, 4});
      dfp::io::write_npz(a.get("dump"), m);
    }
    return 0;
  } catch (const std::invalid_argument& e) {
    std::cerr << "dfp-plan: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "dfp-plan: " << e.what() << "\n";
    return 1;
  }
}
