// dfp-accuracy: how far a reduced-precision model file's plans are from its
// fp32 reference's (docs/precision.md). Both plan the same scenes with the
// same noise (the seeded generator, seed s for both, or a noise tape), and
// each plan's ego trajectory is compared point by point.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include <dfp/error.h>
#include "model/io/readers.h"
#include <dfp/planner.h>
#include "tools/common/cli.h"
#include "tools/common/stats.h"
#include "tools/common/svg.h"

namespace {

const char* kUsage = R"(usage: dfp-accuracy --model reduced.dfp --reference fp32.dfp [--scenes DIR] [--random N] [--seed S]
                    [--noise tape.npz] [--threads T] [--json report.json] [--svg report.svg] [--max-ade M]

Plans every scene of DIR (*.npz, sorted by name; default: the worst-case
scene, every slot valid) with both models and the same noise: N seeds
S, S+1, ... per scene (--random N, default 1; seed default 0), or the noise
tape of --noise (then one plan per scene). Per plan: ADE and FDE of the ego
trajectory against the reference's (m), the largest point distance (m) and
the largest heading difference (rad); over all plans p50, p90, p99 and max
of each. For the first plan of each scene also the signal-to-quantisation-
noise ratio (dB, the reference as the signal) of the encoder's C, the
route's r, the first denoiser call's output and the last call's fused x0,
and of every block's output (the encoder's blocks, then the first denoiser
call's; the lowest over the scenes is printed; --svg draws it and each
plan's ADE). Exit 1 when the largest ADE exceeds --max-ade M (a CI gate), 2 on any
error (usage, files, models). A bf16 model on a CPU without a bf16 GEMM
(AVX512-BF16, aarch64 FEAT_BF16) needs DFP_BF16=emulate, an fp16 model on a
CPU without one (aarch64 FEAT_FHM; x86 has none) DFP_FP16=emulate.
)";

struct Row {
  std::string scene;
  std::uint64_t seed = 0;
  double ade = 0, fde = 0, max = 0, heading = 0;
  // Signal-to-quantisation-noise ratio (dB) of the stages' outputs, the
  // reference's as the signal: the encoder's C, the route's r, the first
  // denoiser call's output (the same inputs in both), the fused x0 of the
  // last call. The first plan of each scene only (recorded with a Trace).
  double sqnr[4] = {NAN, NAN, NAN, NAN};
  // The SQNR of every block's output (Trace::blocks: the encoder's blocks,
  // then the first denoiser call's), the first plan of each scene only.
  std::vector<std::pair<std::string, double>> blocks;
};
constexpr const char* kStages[4] = {"encoder_C", "route_r", "first_call", "last_x0"};

double sqnr_db(const std::vector<float>& ref, const std::vector<float>& got) {
  if (ref.empty() || ref.size() != got.size()) return NAN;
  double s = 0, n = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    s += double(ref[i]) * ref[i];
    n += (double(ref[i]) - got[i]) * (double(ref[i]) - got[i]);
  }
  return n > 0 ? 10 * std::log10(s / n) : INFINITY;
}
const std::vector<float>& first_out(const dfp::Trace& t) { return t.g_out.empty() ? t.u_out.at(0) : t.g_out.at(0); }

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

nlohmann::json db_json(double db) {
  return std::isnan(db) ? nlohmann::json(nullptr) : std::isinf(db) ? nlohmann::json("inf") : nlohmann::json(db);
}

// Per block, the lowest SQNR over the scenes' first plans (where precision is lost).
std::vector<std::pair<std::string, double>> worst_blocks(const std::vector<Row>& rows) {
  std::vector<std::pair<std::string, double>> out;
  for (const Row& r : rows)
    for (std::size_t k = 0; k < r.blocks.size(); ++k) {
      if (out.size() <= k) out.push_back(r.blocks[k]);
      else if (r.blocks[k].second < out[k].second) out[k].second = r.blocks[k].second;
    }
  return out;
}

void print_blocks(const std::vector<Row>& rows) {
  const auto worst = worst_blocks(rows);
  if (worst.empty()) return;
  std::printf("SQNR dB per block, lowest over the scenes (the encoder's blocks, then the first denoiser call's):\n");
  for (const auto& [name, db] : worst) std::printf("  %-28s %7.1f\n", name.c_str(), db);
}

// --svg: the SQNR per block (bars, lowest over the scenes) and the ADE of every plan.
void write_svg(const std::string& path, const std::vector<Row>& rows, const std::string& precision, double worst_ade,
               double max_ade) {
  namespace svg = dfp::svg;
  const auto blocks = worst_blocks(rows);
  const double W = 760, bar = 16, top = 50;
  const double H1 = top + bar * double(std::max<std::size_t>(blocks.size(), 1)) + 40, H2 = 220;
  svg::Document d(W, H1 + H2);
  d.title("dfp-accuracy: " + precision + " against fp32");
  d.text(10, 20, "dfp-accuracy: " + precision + " against the fp32 reference, " + std::to_string(rows.size()) + " plans", 14);
  d.text(10, 38, "SQNR of each block's output, dB (lowest over the scenes' first plans; higher is closer)", 11, "start", "#555");
  double hi = 10;
  for (const auto& b : blocks)
    if (std::isfinite(b.second)) hi = std::max(hi, b.second);
  const double left = 200, span = W - left - 60;
  for (double t : svg::ticks(0, hi, 6)) {
    const double x = left + t / hi * span;
    d.line(x, top - 4, x, top + bar * double(blocks.size()), svg::Style("#ddd", "none", 1));
    d.text(x, top + bar * double(blocks.size()) + 14, num(t), 10, "middle", "#555");
  }
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const double y = top + bar * double(i), db = blocks[i].second;
    const double v = std::isfinite(db) ? std::max(db, 0.0) : hi;
    d.text(left - 6, y + bar * 0.7, blocks[i].first, 10, "end");
    d.rect(left, y + 2, v / hi * span, bar - 4, svg::Style("none", blocks[i].first.rfind("encoder", 0) == 0 || blocks[i].first.rfind("route", 0) == 0 ? svg::colour(0) : svg::colour(1)));
    d.text(left + v / hi * span + 4, y + bar * 0.7, std::isfinite(db) ? num(std::round(db * 10) / 10) : "inf", 10);
  }
  // ADE per plan, in run order, with the gate.
  const double t2 = H1 + 20, h2 = H2 - 60, l2 = 60, w2 = W - 90;
  double amax = std::max(worst_ade, max_ade > 0 ? max_ade : 0.0);
  if (!(amax > 0)) amax = 1;
  amax *= 1.1;
  d.text(10, t2 - 4, "ADE of each plan against the reference's, m" + std::string(max_ade >= 0 ? " (dashed: --max-ade)" : ""), 11, "start", "#555");
  svg::Frame f;
  f.x0 = -0.5, f.x1 = double(rows.size()) - 0.5, f.y0 = 0, f.y1 = amax;
  f.left = l2, f.top = t2 + 6, f.width = w2, f.height = h2;
  for (double t : svg::ticks(0, amax, 5)) {
    d.line(l2, f.py(t), l2 + w2, f.py(t), svg::Style("#ddd", "none", 1));
    d.text(l2 - 4, f.py(t) + 3, num(t), 10, "end", "#555");
  }
  const double bw = std::max(1.0, f.sx() * 0.7);
  for (std::size_t i = 0; i < rows.size(); ++i)
    d.rect(f.px(double(i)) - bw / 2, f.py(rows[i].ade), bw, f.py(0) - f.py(rows[i].ade), svg::Style("none", svg::colour(2)));
  if (max_ade >= 0) d.line(l2, f.py(max_ade), l2 + w2, f.py(max_ade), svg::Style("#d62728", "none", 1.5, -1, "5 3"));
  d.save(path);
}

double angle_diff(double a, double b) {
  double d = std::fmod(std::fabs(a - b), 2 * M_PI);
  return d > M_PI ? 2 * M_PI - d : d;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    dfp::cli::Args a(argc, argv, {"help"});
    if (a.has("help") || argc == 1) {
      std::cout << kUsage;
      return a.has("help") ? 0 : 2;
    }
    a.only({"model", "reference", "scenes", "random", "seed", "noise", "threads", "json", "svg", "max-ade"});
    if (!a.has("model") || !a.has("reference")) throw std::invalid_argument("need --model and --reference");
    const auto model = dfp::Model::load(a.get("model"));
    const auto ref = dfp::Model::load(a.get("reference"));
    if (model->config().signature() != ref->config().signature())
      throw dfp::Error("--model is " + model->config().signature() + ", --reference " + ref->config().signature() +
                       ": expected the same network");
    const int runs = int(a.integer("random", 1, 1, 100000));
    const auto seed0 = std::uint64_t(a.integer("seed", 0, 0, dfp::cli::kMaxSeed));
    const double max_ade = a.number("max-ade", -1, 0, 1e6);
    dfp::PlannerOptions po;
    po.threads = int(a.integer("threads", 2, 1, 64));
    dfp::Planner pm(model, po), pr(ref, po);

    std::vector<std::pair<std::string, dfp::Scene>> scenes;
    if (a.has("scenes")) {
      std::vector<std::filesystem::path> files;
      for (const auto& e : std::filesystem::directory_iterator(a.get("scenes")))
        if (e.path().extension() == ".npz") files.push_back(e.path());
      std::sort(files.begin(), files.end());
      if (files.empty()) throw dfp::Error(a.get("scenes") + ": no .npz scene");
      for (const auto& f : files) scenes.emplace_back(f.filename().string(), dfp::Scene::from_npz(f.string(), model->config()));
    } else {
      scenes.emplace_back("worst-case", dfp::Scene::worst_case(model->config()));
    }
    dfp::NoiseTape tape;
    const bool taped = a.has("noise");
    if (taped) {
      const auto m = dfp::io::read_npz(a.get("noise"));
      auto get = [&](const char* k) { return m.count(k) ? m.at(k).to_f32() : std::vector<float>{}; };
      tape.x_T = m.count("x_init") ? get("x_init") : get("x_T");
      tape.eps_u = get("eps_u"), tape.eps_g = get("eps_g"), tape.eps = get("eps");
    }

    std::vector<Row> rows;
    dfp::Plan p, q;
    for (const auto& [name, scene] : scenes)
      for (int r = 0; r < (taped ? 1 : runs); ++r) {
        dfp::PlanOptions o;
        o.seed = seed0 + std::uint64_t(r);
        if (taped) o.noise = &tape;
        dfp::Trace tm, tr;
        if (r == 0) o.trace = &tm;
        pm.plan(scene, o, p);
        if (r == 0) o.trace = &tr;
        pr.plan(scene, o, q);
        Row row;
        row.scene = name;
        row.seed = o.seed;
        if (r == 0) {
          row.sqnr[0] = sqnr_db(tr.C, tm.C);
          row.sqnr[1] = sqnr_db(tr.r, tm.r);
          if (!tr.u_out.empty() || !tr.g_out.empty()) row.sqnr[2] = sqnr_db(first_out(tr), first_out(tm));
          if (!tr.x0_fused.empty()) row.sqnr[3] = sqnr_db(tr.x0_fused.back(), tm.x0_fused.back());
          if (tr.blocks.size() != tm.blocks.size())
            throw dfp::Error("internal: " + std::to_string(tm.blocks.size()) + " traced blocks, the reference " +
                             std::to_string(tr.blocks.size()));
          for (std::size_t k = 0; k < tr.blocks.size(); ++k)
            row.blocks.emplace_back(tr.blocks[k].name, sqnr_db(tr.blocks[k].out, tm.blocks[k].out));
        }
        for (std::size_t k = 0; k < p.ego.size(); ++k) {
          const double d = std::hypot(double(p.ego[k].x) - q.ego[k].x, double(p.ego[k].y) - q.ego[k].y);
          row.ade += d;
          row.max = std::max(row.max, d);
          row.heading = std::max(row.heading, angle_diff(p.ego[k].heading, q.ego[k].heading));
          if (k + 1 == p.ego.size()) row.fde = d;
        }
        row.ade /= double(p.ego.size());
        rows.push_back(row);
      }

    using nlohmann::json;
    json summary;
    double worst_ade = 0;
    for (const char* key : {"ade_m", "fde_m", "max_m", "heading_rad"}) {
      std::vector<double> v;
      for (const Row& r : rows)
        v.push_back(key[0] == 'a' ? r.ade : key[0] == 'f' ? r.fde : key[0] == 'm' ? r.max : r.heading);
      std::sort(v.begin(), v.end());
      summary[key] = {{"p50", dfp::stats::percentile(v, 50)}, {"p90", dfp::stats::percentile(v, 90)},
                      {"p99", dfp::stats::percentile(v, 99)}, {"max", v.back()}};
      if (key[0] == 'a') worst_ade = v.back();
    }
    const bool pass = max_ade < 0 || worst_ade <= max_ade;
    std::printf("model %s (%s, bf16 GEMMs %s, fp16 GEMMs %s) against %s (%s), %zu plans\n", a.get("model").c_str(),
                model->precision().c_str(), model->bf16_path(), model->fp16_path(), a.get("reference").c_str(),
                ref->precision().c_str(), rows.size());
    std::printf("%-24s %8s %10s %10s %10s %12s   SQNR dB: C, r, first call, last x0\n", "scene", "seed", "ADE m", "FDE m",
                "max m", "heading rad");
    for (const Row& r : rows) {
      std::printf("%-24.24s %8llu %10.4f %10.4f %10.4f %12.5f", r.scene.c_str(), static_cast<unsigned long long>(r.seed),
                  r.ade, r.fde, r.max, r.heading);
      if (!std::isnan(r.sqnr[0])) std::printf("   %6.1f %6.1f %6.1f %6.1f", r.sqnr[0], r.sqnr[1], r.sqnr[2], r.sqnr[3]);
      std::printf("\n");
    }
    for (const char* key : {"ade_m", "fde_m", "max_m", "heading_rad"})
      std::printf("%-12s p50 %.4f  p90 %.4f  p99 %.4f  max %.4f\n", key, summary[key]["p50"].get<double>(),
                  summary[key]["p90"].get<double>(), summary[key]["p99"].get<double>(), summary[key]["max"].get<double>());
    print_blocks(rows);
    if (max_ade >= 0)
      std::printf("%s: largest ADE %.4f m %s --max-ade %.4f m\n", pass ? "pass" : "FAIL", worst_ade, pass ? "<=" : ">", max_ade);
    if (a.has("json")) {
      json j = {{"schema", "dfp-accuracy/1"},
                {"model", a.get("model")},
                {"precision", model->precision()},
                {"bf16_path", model->bf16_path()},
                {"fp16_path", model->fp16_path()},
                {"reference", a.get("reference")},
                {"reference_precision", ref->precision()},
                {"signature", model->config().signature()},
                {"noise", taped ? json(a.get("noise")) : json(nullptr)},
                {"summary", summary},
                {"max_ade_m", max_ade >= 0 ? json(max_ade) : json(nullptr)},
                {"pass", pass}};
      for (const Row& r : rows) {
        json pl = {{"scene", r.scene}, {"seed", r.seed}, {"ade_m", r.ade}, {"fde_m", r.fde}, {"max_m", r.max},
                   {"heading_rad", r.heading}};
        if (!std::isnan(r.sqnr[0])) {
          json s;
          for (int k = 0; k < 4; ++k)
            s[kStages[k]] = std::isnan(r.sqnr[k]) ? json(nullptr) : std::isinf(r.sqnr[k]) ? json("inf") : json(r.sqnr[k]);
          pl["sqnr_db"] = s;
          json bl = json::array();
          for (const auto& [name, db] : r.blocks) bl.push_back({{"name", name}, {"sqnr_db", db_json(db)}});
          pl["blocks"] = bl;
        }
        j["plans"].push_back(pl);
      }
      std::ofstream f(a.get("json"));
      f << j.dump(1) << "\n";
      if (!f) throw dfp::Error(a.get("json") + ": write failed");
    }
    if (a.has("svg")) write_svg(a.get("svg"), rows, model->precision(), worst_ade, max_ade);
    return pass ? 0 : 1;
  } catch (const std::invalid_argument& e) {
    std::cerr << "dfp-accuracy: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "dfp-accuracy: " << e.what() << "\n";
    return 2;
  }
}
