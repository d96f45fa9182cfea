// dfp-plan: plans one scene with a model file and prints, or writes as JSON
// or CSV, the trajectory; --dump writes the intermediate tensors for parity
// debugging; --repeat N times N plans and prints a latency summary.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "kernels/kernels.h"
#include "model/io/error.h"
#include "model/io/readers.h"
#include "runtime/planner.h"
#include "tools/common/cli.h"

namespace {

const char* kUsage = R"(usage: dfp-plan --model model.dfp [--scene scene.npz | --worst-case] [options]
  --json out.json     write {"trajectory": [{"t", "x", "y", "heading"}, ...], ...}
  --csv out.csv       write rows t,x,y,heading (DP: agent,t,x,y,heading)
  --seed S            seed of the noise generator (default 0)
  --w W --beta B --steps K --sigma-init S   override the model's sampler defaults
  --noise tape.npz    use a noise tape (DFP: x_T, eps_u, eps_g; DP: eps) instead of the generator
  --dump out.npz      write C, r and every denoiser call's inputs and outputs
  --threads T         planner threads (default 2)
  --repeat N          plan N times and print latency percentiles
  --quiet             print no trajectory
The ISA path can be forced with DFP_ISA=scalar|sse4.2|avx2|avx512.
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

}  // namespace

int main(int argc, char** argv) {
  try {
    dfp::cli::Args a(argc, argv, {"help", "worst-case", "quiet"});
    if (a.has("help") || argc == 1) {
      std::cout << kUsage;
      return a.has("help") ? 0 : 2;
    }
    a.only({"help", "model", "scene", "worst-case", "json", "csv", "seed", "w", "beta", "steps", "sigma-init",
            "noise", "dump", "threads", "repeat", "quiet"});
    if (!a.has("model")) throw std::invalid_argument("missing --model");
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
    po.threads = int(a.integer("threads", 2));
    dfp::Planner planner(model, po);
    dfp::PlanOptions opt;
    opt.seed = std::uint64_t(a.integer("seed", 0));
    if (a.has("w")) opt.cfg_weight = float(a.number("w", 0));
    if (a.has("beta")) opt.history_anneal_beta = float(a.number("beta", 0));
    if (a.has("sigma-init")) opt.init_noise_std = float(a.number("sigma-init", 0));
    if (a.has("steps")) opt.steps = int(a.integer("steps", 10));
    dfp::NoiseTape tape;
    if (a.has("noise")) {
      const std::string f = a.get("noise");
      auto m = dfp::io::read_npz(f);
      if (c.arch == dfp::Arch::dfp) {
        tape.x_T = take(m, f, "x_T");
        tape.eps_u = take(m, f, "eps_u");
        tape.eps_g = take(m, f, "eps_g");
      } else {
        tape.eps = take(m, f, "eps");
      }
      opt.noise = &tape;
    }
    dfp::Trace trace;
    if (a.has("dump")) opt.trace = &trace;

    dfp::Plan plan;
    planner.plan(scene, opt, plan);

    const long repeat = a.integer("repeat", 0);
    if (repeat > 0) {
      dfp::PlanOptions timed = opt;
      timed.trace = nullptr;
      std::vector<double> ms;
      for (long i = 0; i < repeat; ++i) {
        auto t0 = std::chrono::steady_clock::now();
        planner.plan(scene, timed, plan);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      }
      std::sort(ms.begin(), ms.end());
      auto pct = [&](double p) { return ms[std::min(ms.size() - 1, std::size_t(p / 100.0 * double(ms.size())))]; };
      std::printf("latency over %ld plans (%d threads, %s path): min %.3f ms  p50 %.3f  p90 %.3f  p99 %.3f  max %.3f\n",
                  repeat, planner.threads(), dfp::kernels::isa_name(dfp::kernels::active_isa()), ms.front(), pct(50),
                  pct(90), pct(99), ms.back());
    }

    if (!a.has("quiet")) {
      std::printf("%s plan, %zu points (t [s], x [m], y [m], heading [rad]):\n", dfp::arch_name(c.arch),
                  plan.ego.size());
      for (std::size_t i = 0; i < plan.ego.size(); i += (i + 10 < plan.ego.size() ? 10 : 1)) {
        const auto& p = plan.ego[i];
        std::printf("  t %4.1f  x %9.3f  y %9.3f  heading %7.4f\n", double(p.t), double(p.x), double(p.y),
                    double(p.heading));
        if (i + 1 == plan.ego.size()) break;
        if (i + 10 >= plan.ego.size()) i = plan.ego.size() - 2;
      }
    }
    auto points = [](const std::vector<dfp::TrajectoryPoint>& tr) {
      nlohmann::json arr = nlohmann::json::array();
      for (const auto& p : tr) arr.push_back({{"t", p.t}, {"x", p.x}, {"y", p.y}, {"heading", p.heading}});
      return arr;
    };
    if (a.has("json")) {
      nlohmann::json j;
      j["architecture"] = dfp::arch_name(c.arch);
      j["signature"] = c.signature();
      j["seed"] = opt.seed;
      j["trajectory"] = points(plan.ego);
      if (c.arch == dfp::Arch::dp) {
        j["neighbors"] = nlohmann::json::array();
        for (const auto& n : plan.neighbors) j["neighbors"].push_back(points(n));
      }
      std::ofstream f(a.get("json"));
      f << j.dump(1) << "\n";
      if (!f) throw dfp::Error(a.get("json") + ": write failed");
    }
    if (a.has("csv")) {
      std::ofstream f(a.get("csv"));
      if (c.arch == dfp::Arch::dfp) {
        f << "t,x,y,heading\n";
        for (const auto& p : plan.ego) f << p.t << "," << p.x << "," << p.y << "," << p.heading << "\n";
      } else {
        f << "agent,t,x,y,heading\n";
        for (const auto& p : plan.ego) f << 0 << "," << p.t << "," << p.x << "," << p.y << "," << p.heading << "\n";
        for (std::size_t n = 0; n < plan.neighbors.size(); ++n)
          for (const auto& p : plan.neighbors[n])
            f << n + 1 << "," << p.t << "," << p.x << "," << p.y << "," << p.heading << "\n";
      }
      if (!f) throw dfp::Error(a.get("csv") + ": write failed");
    }
    if (a.has("dump")) {
      dfp::io::TensorMap m;
      const int D = c.hidden_dim, Nc = c.context_tokens(), N = c.denoiser_tokens(), tok = c.token_dim();
      m["C"] = raw(trace.C, {Nc, D});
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
