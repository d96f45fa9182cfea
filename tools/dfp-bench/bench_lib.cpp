#include "tools/dfp-bench/bench_lib.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include <dfp/error.h>
#include "tools/common/svg.h"
#include "tools/dfp-bench/version.h"  // generated: DFP_BENCH_COMMIT

namespace dfp::bench {

using nlohmann::json;

std::string phase_list() {
  std::string s;
  for (const char* p : kPhases) s += (s.empty() ? "" : ", ") + std::string(p);
  return s;
}

bool known_phase(const std::string& name) {
  return std::find(std::begin(kPhases), std::end(kPhases), name) != std::end(kPhases);
}

std::string format(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// ---- scenes ------------------------------------------------------------------

const Phase* SceneRun::find(const std::string& phase) const {
  for (const auto& p : phases)
    if (p.name == phase) return &p;
  return nullptr;
}

Phase* SceneRun::find(const std::string& phase) {
  return const_cast<Phase*>(static_cast<const SceneRun*>(this)->find(phase));
}

std::size_t SceneRun::plans() const {
  const Phase* p = find("plan");
  if (!p && !phases.empty()) p = &phases.front();
  return p ? p->samples_ms.size() : 0;
}

void SceneRun::append_block(const SceneRun& more) {
  if (phases.empty()) {
    for (const auto& p : more.phases) phases.push_back({p.name, {}, p.gflop});
  }
  for (auto& p : phases) {
    const Phase* m = more.find(p.name);
    if (!m) throw Error("scene " + name + ": a block without phase '" + p.name + "'");
    p.samples_ms.insert(p.samples_ms.end(), m->samples_ms.begin(), m->samples_ms.end());
  }
  blocks.push_back(long(more.plans()));
}

double peak_fraction(const Phase& p, double peak_gflops) {
  if (!(p.gflop > 0) || !(peak_gflops > 0) || p.samples_ms.empty()) return 0;
  const double p50 = stats::summarize(p.samples_ms).p50;
  return p50 > 0 ? p.gflop / (p50 * 1e-3) / peak_gflops : 0;
}

long count_misses(const SceneRun& s, double deadline_ms) {
  const Phase* p = s.find("plan");
  if (!p || !(deadline_ms > 0)) return -1;
  long n = 0;
  for (double ms : p->samples_ms) n += ms > deadline_ms;
  return n;
}

// ---- recording ---------------------------------------------------------------

Recorder::Recorder(std::string scene, long runs, int calls_per_plan) {
  run_.name = std::move(scene);
  for (const PhaseInfo& info : kPhaseInfo) {
    Phase p;
    p.name = info.name;
    p.samples_ms.reserve(std::size_t(runs) * (info.per_call ? std::size_t(calls_per_plan) : 1));
    run_.phases.push_back(std::move(p));
  }
}

void Recorder::add(const PhaseTimes& t, double wall_ms) {
  // kPhases order: "plan", then include/dfp/phases.inc line by line.
  Phase* p = run_.phases.data();
  (p++)->samples_ms.push_back(wall_ms);
#define DFP_PLAN_PHASE(name, what) (p++)->samples_ms.push_back(t.name);
#define DFP_CALL_PHASE(name, what)                   \
  {                                                  \
    double sum = 0;                                  \
    for (int i = 0; i < t.calls; ++i) {              \
      p->samples_ms.push_back(t.name[i]);            \
      sum += t.name[i];                              \
    }                                                \
    ++p;                                             \
    (p++)->samples_ms.push_back(sum);                \
  }
#include <dfp/phases.inc>
}

SceneRun Recorder::finish(double deadline_ms) {
  run_.deadline_misses = count_misses(run_, deadline_ms);
  return std::move(run_);
}

// ---- facts -------------------------------------------------------------------

std::string build_commit() { return DFP_BENCH_COMMIT; }

std::string cpu_model(const std::string& text) {
  // The trimmed value of the first line starting with `key`, or "".
  auto value = [&](const char* key) -> std::string {
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      if (line.rfind(key, 0) != 0) continue;
      const auto colon = line.find(':');
      if (colon == std::string::npos) continue;
      std::string v = line.substr(colon + 1);
      const auto b = v.find_first_not_of(" \t"), e = v.find_last_not_of(" \t\r");
      if (b != std::string::npos) return v.substr(b, e - b + 1);
    }
    return "";
  };
  if (std::string m = value("model name"); !m.empty()) return m;
  // aarch64 Linux names no model, only the MIDR fields (implementer 0x41 is
  // Arm; part 0xd42 is a Cortex-A78AE, 0xd0b an A76, 0xd08 an A72).
  const std::string implementer = value("CPU implementer"), part = value("CPU part");
  if (!implementer.empty() && !part.empty()) return "CPU implementer " + implementer + " part " + part;
  return "unknown";
}

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  if (!f) return "unknown";
  std::stringstream ss;
  ss << f.rdbuf();
  return cpu_model(ss.str());
}

std::string pinning_of(const Planner& planner) {
  std::string s;
  for (int c : planner.cores()) {
    if (!s.empty()) s += ',';
    s += std::to_string(c);
  }
  return s.empty() ? std::string("not pinned") : "pinned to CPUs " + s;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// ---- JSON --------------------------------------------------------------------

namespace {

// 0.1 microsecond resolution keeps the files small and loses nothing real.
double round_ms(double v) { return std::round(v * 1e4) / 1e4; }

json phase_json(const Phase& p, const SceneRun& s, double peak_gflops) {
  const Stats st = stats::summarize(p.samples_ms);
  json j = {{"samples", st.n},         {"min_ms", round_ms(st.min)},   {"p50_ms", round_ms(st.p50)},
            {"p90_ms", round_ms(st.p90)}, {"p99_ms", round_ms(st.p99)},   {"max_ms", round_ms(st.max)},
            {"mean_ms", round_ms(st.mean)}, {"stddev_ms", round_ms(st.stddev)}};
  if (p.name == "plan" && s.deadline_misses >= 0) j["deadline_misses"] = s.deadline_misses;
  json samples = json::array();
  for (double v : p.samples_ms) samples.push_back(round_ms(v));
  j["samples_ms"] = std::move(samples);
  if (p.gflop > 0) {
    j["gflop"] = std::round(p.gflop * 1e6) / 1e6;
    if (peak_gflops > 0) j["peak_fraction"] = std::round(peak_fraction(p, peak_gflops) * 1e4) / 1e4;
  }
  return j;
}

template <class T>
T field(const json& j, const char* key, const std::string& what) {
  if (!j.is_object() || !j.contains(key)) throw Error(what + ": missing field '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    throw Error(what + ": field '" + key + "' has the wrong type (" + j.at(key).type_name() + ")");
  }
}

// The samples of one phase: a non-empty array of finite, non-negative numbers.
std::vector<double> samples_from_json(const json& pj, const std::string& what) {
  if (!pj.is_object() || !pj.contains("samples_ms")) throw Error(what + ": missing field 'samples_ms'");
  const json& a = pj.at("samples_ms");
  if (!a.is_array()) throw Error(what + ": field 'samples_ms' is not an array (" + a.type_name() + ")");
  if (a.empty()) throw Error(what + ": 'samples_ms' is empty (a report needs at least one sample per phase)");
  std::vector<double> v;
  v.reserve(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const json& x = a[i];
    if (!x.is_number())
      throw Error(what + ": samples_ms[" + std::to_string(i) + "] is not a number (" + x.type_name() + ")");
    const double d = x.get<double>();
    if (!std::isfinite(d) || d < 0)
      throw Error(what + ": samples_ms[" + std::to_string(i) + "] = " + x.dump() +
                  ": expected a finite time >= 0 ms");
    v.push_back(d);
  }
  return v;
}

std::vector<long> blocks_from_json(const json& j, std::size_t plans, const std::string& what) {
  if (!j.contains("blocks")) return {};
  const json& b = j.at("blocks");
  if (!b.is_array() || b.empty()) throw Error(what + ": 'blocks' must be a non-empty array of plan counts");
  std::vector<long> v;
  long sum = 0;
  for (const json& x : b) {
    if (!x.is_number_integer() || x.get<long>() < 1) throw Error(what + ": 'blocks' holds " + x.dump() +
                                                                 ": expected plan counts >= 1");
    v.push_back(x.get<long>());
    sum += v.back();
  }
  if (std::size_t(sum) != plans)
    throw Error(what + ": 'blocks' add up to " + std::to_string(sum) + " plans, the phases have " +
                std::to_string(plans));
  return v;
}

json scene_json(const SceneRun& s, double peak_gflops) {
  json j = {{"phases", phases_json(s, peak_gflops)}};
  if (!s.blocks.empty()) j["blocks"] = s.blocks;
  return j;
}

}  // namespace

json phases_json(const SceneRun& s, double peak_gflops) {
  json j = json::object();
  for (const auto& p : s.phases) j[p.name] = phase_json(p, s, peak_gflops);
  return j;
}

SceneRun scene_from_json(const json& phases, const std::string& name, const std::string& what) {
  const std::string w = what + ": scene '" + name + "'";
  if (!phases.is_object()) throw Error(w + ": 'phases' is not an object");
  SceneRun s;
  s.name = name;
  // Known phases in report order, then any others (a newer tool's) in file order.
  std::vector<std::string> order(std::begin(kPhases), std::end(kPhases));
  for (const auto& [k, v] : phases.items())
    if (std::find(order.begin(), order.end(), k) == order.end()) order.push_back(k);
  for (const auto& k : order) {
    if (!phases.contains(k)) continue;
    const json& pj = phases.at(k);
    const std::string wp = w + ": phase '" + k + "'";
    s.phases.push_back({k, samples_from_json(pj, wp), 0});
    if (pj.contains("gflop")) {
      const double g = field<double>(pj, "gflop", wp);
      if (!std::isfinite(g) || g < 0) throw Error(wp + ": gflop = " + pj.at("gflop").dump() + ": expected a number >= 0");
      s.phases.back().gflop = g;
    }
    if (k == "plan" && pj.contains("deadline_misses")) s.deadline_misses = field<long>(pj, "deadline_misses", wp);
  }
  if (s.phases.empty()) throw Error(w + ": no phases");
  return s;
}

json meta_json(const Meta& m) {
  json meta = {{"tool", m.tool},       {"commit", m.commit},   {"signature", m.signature},
               {"architecture", m.architecture}, {"model", m.model}, {"cpu", m.cpu},
               {"isa", m.isa},         {"threads", m.threads}, {"pinning", m.pinning},
               {"date", m.date},       {"runs", m.runs},       {"warmup", m.warmup},
               {"steps", m.steps},     {"seed", m.seed}};
  meta["deadline_ms"] = m.deadline_ms > 0 ? json(m.deadline_ms) : json(nullptr);
  meta["interleave"] = m.interleave_id.empty()
                           ? json(nullptr)
                           : json{{"id", m.interleave_id}, {"side", m.interleave_side}, {"order", m.interleave_order}};
  if (!m.kernels.empty()) meta["kernels"] = m.kernels;
  meta["precision"] = m.precision;
  meta["bf16_path"] = m.bf16_path;
  meta["fp16_path"] = m.fp16_path;
  meta["fma_peak_gflops"] = m.fma_peak_gflops > 0 ? json(std::round(m.fma_peak_gflops * 10) / 10) : json(nullptr);
  meta["bf16_peak_gflops"] = m.bf16_peak_gflops > 0 ? json(std::round(m.bf16_peak_gflops * 10) / 10) : json(nullptr);
  meta["peak"] = m.peak_name();
  return meta;
}

Meta meta_from_json(const json& m, const std::string& w) {
  Meta r;
  if (!m.is_object()) throw Error(w + ": not an object");
  auto str = [&](const char* k, std::string dflt) {
    return m.contains(k) && m.at(k).is_string() ? m.at(k).get<std::string>() : dflt;
  };
  r.tool = str("tool", "dfp-bench");
  r.commit = str("commit", "unknown");
  r.signature = field<std::string>(m, "signature", w);
  r.architecture = str("architecture", "");
  r.model = str("model", "");
  r.cpu = str("cpu", "unknown");
  r.isa = str("isa", "");
  r.pinning = str("pinning", "not pinned");
  r.date = str("date", "");
  r.threads = m.contains("threads") ? field<int>(m, "threads", w) : 0;
  r.runs = m.contains("runs") ? field<long>(m, "runs", w) : 0;
  r.warmup = m.contains("warmup") ? field<long>(m, "warmup", w) : 0;
  r.steps = m.contains("steps") ? field<int>(m, "steps", w) : 0;
  r.seed = m.contains("seed") ? field<std::uint64_t>(m, "seed", w) : 0;
  r.deadline_ms = m.contains("deadline_ms") && m.at("deadline_ms").is_number() ? m.at("deadline_ms").get<double>() : 0;
  if (!std::isfinite(r.deadline_ms) || r.deadline_ms < 0)
    throw Error(w + ": deadline_ms = " + m.at("deadline_ms").dump() + ": expected a time > 0 ms or null");
  r.kernels = str("kernels", "");
  r.precision = str("precision", "fp32");  // reports written before precisions were recorded: fp32
  r.bf16_path = str("bf16_path", "none");
  r.fp16_path = str("fp16_path", "none");  // reports written before fp16: none
  r.fma_peak_gflops =
      m.contains("fma_peak_gflops") && m.at("fma_peak_gflops").is_number() ? m.at("fma_peak_gflops").get<double>() : 0;
  if (!std::isfinite(r.fma_peak_gflops) || r.fma_peak_gflops < 0)
    throw Error(w + ": fma_peak_gflops = " + m.at("fma_peak_gflops").dump() + ": expected GFLOP/s > 0 or null");
  r.bf16_peak_gflops =
      m.contains("bf16_peak_gflops") && m.at("bf16_peak_gflops").is_number() ? m.at("bf16_peak_gflops").get<double>() : 0;
  if (!std::isfinite(r.bf16_peak_gflops) || r.bf16_peak_gflops < 0)
    throw Error(w + ": bf16_peak_gflops = " + m.at("bf16_peak_gflops").dump() + ": expected GFLOP/s > 0 or null");
  if (m.contains("interleave") && m.at("interleave").is_object()) {
    const json& iv = m.at("interleave");
    r.interleave_id = field<std::string>(iv, "id", w + ".interleave");
    r.interleave_side = field<std::string>(iv, "side", w + ".interleave");
    r.interleave_order = iv.contains("order") && iv.at("order").is_string() ? iv.at("order").get<std::string>() : "";
  }
  return r;
}

json to_json(const Report& r) {
  json meta = meta_json(r.meta);
  meta["scene"] = r.scenes.empty() ? "" : r.scenes[0].name;
  json j = {{"schema", "dfp-bench/1"}, {"meta", meta}};
  const double peak = r.meta.plan_peak_gflops();
  j["phases"] = r.scenes.empty() ? json::object() : phases_json(r.scenes[0], peak);
  if (!r.scenes.empty() && !r.scenes[0].blocks.empty()) j["blocks"] = r.scenes[0].blocks;
  json others = json::array();
  for (std::size_t i = 1; i < r.scenes.size(); ++i) {
    json s = scene_json(r.scenes[i], peak);
    s["name"] = r.scenes[i].name;
    others.push_back(std::move(s));
  }
  j["other_scenes"] = std::move(others);
  return j;
}

Report from_json(const json& j, const std::string& what) {
  Report r;
  if (!j.is_object()) throw Error(what + ": not a JSON object");
  if (!j.contains("meta")) throw Error(what + ": missing field 'meta'");
  const json& m = j.at("meta");
  r.meta = meta_from_json(m, what + ": meta");
  if (!j.contains("phases")) throw Error(what + ": missing field 'phases'");
  const std::string first = m.contains("scene") && m.at("scene").is_string() ? m.at("scene").get<std::string>()
                                                                             : "scene";
  r.scenes.push_back(scene_from_json(j.at("phases"), first, what));
  r.scenes.back().blocks = blocks_from_json(j, r.scenes.back().plans(), what + ": scene '" + first + "'");
  if (j.contains("other_scenes")) {
    if (!j.at("other_scenes").is_array()) throw Error(what + ": 'other_scenes' is not an array");
    for (const auto& s : j.at("other_scenes")) {
      const std::string name = field<std::string>(s, "name", what + ": other_scenes");
      if (!s.contains("phases")) throw Error(what + ": scene '" + name + "': missing field 'phases'");
      r.scenes.push_back(scene_from_json(s.at("phases"), name, what));
      r.scenes.back().blocks = blocks_from_json(s, r.scenes.back().plans(), what + ": scene '" + name + "'");
    }
  }
  return r;
}

void save_json(const Report& r, const std::string& path) {
  std::ofstream f(path);
  f << to_json(r).dump(1) << "\n";
  if (!f) throw Error(path + ": write failed");
}

Report load_json(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open the report");
  // Read whole, then parse from memory: nlohmann's stream input reads a
  // character at a time, several times slower on a large report.
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(path + ": not JSON (" + e.what() + ")");
  }
  return from_json(j, path);
}

// ---- CSV and the table -----------------------------------------------------

const char* const kCsvHeader =
    "scene,phase,samples,min_ms,p50_ms,p90_ms,p99_ms,max_ms,mean_ms,stddev_ms,deadline_ms,deadline_misses,"
    "commit,signature,cpu,isa,threads,pinning,date";

namespace {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

}  // namespace

std::string to_csv(const Report& r) {
  const Meta& m = r.meta;
  std::string o = std::string(kCsvHeader) + "\n";
  for (const auto& s : r.scenes)
    for (const auto& p : s.phases) {
      const Stats st = stats::summarize(p.samples_ms);
      std::vector<std::string> row = {csv_field(s.name), csv_field(p.name), std::to_string(st.n)};
      for (double v : {st.min, st.p50, st.p90, st.p99, st.max, st.mean, st.stddev}) row.push_back(format("%.4f", v));
      row.push_back(m.deadline_ms > 0 ? format("%g", m.deadline_ms) : std::string());
      row.push_back(p.name == "plan" && s.deadline_misses >= 0 ? std::to_string(s.deadline_misses) : std::string());
      for (const std::string* f : {&m.commit, &m.signature, &m.cpu, &m.isa}) row.push_back(csv_field(*f));
      row.push_back(std::to_string(m.threads));
      row.push_back(csv_field(m.pinning));
      row.push_back(csv_field(m.date));
      for (std::size_t i = 0; i < row.size(); ++i) {
        if (i) o += ',';
        o += row[i];
      }
      o += '\n';
    }
  return o;
}

std::string meta_lines(const Meta& m) {
  std::string o = "commit " + m.commit + "  date " + m.date + "\n";
  o += "model " + m.signature + (m.model.empty() ? "" : " (" + m.model + ")") + "\n";
  o += "cpu " + m.cpu + "  isa " + m.isa + "  threads " + std::to_string(m.threads) + ", " + m.pinning + "\n";
  o += "precision " + m.precision + (m.bf16_path != "none" ? " (bf16 GEMMs: " + m.bf16_path + ")" : std::string()) +
       (m.fp16_path != "none" ? " (fp16 GEMMs: " + m.fp16_path + ")" : std::string()) + "\n";
  if (!m.kernels.empty() || m.fma_peak_gflops > 0) {
    o += "kernels " + (m.kernels.empty() ? std::string("not recorded") : m.kernels);
    o += m.fma_peak_gflops > 0 ? format("  FMA peak %.1f GFLOP/s", m.fma_peak_gflops) +
                                     " (" + std::to_string(m.threads) + " threads, probed in this run)"
                               : std::string("  FMA peak not probed");
    if (m.bf16_peak_gflops > 0)
      o += format("  VDPBF16PS peak %.1f GFLOP/s (the peak column's: bf16 GEMMs on avx512bf16)", m.bf16_peak_gflops);
    o += "\n";
  }
  return o;
}

std::string table(const Report& r) {
  const Meta& m = r.meta;
  std::string o = meta_lines(m);
  for (const auto& s : r.scenes) {
    o += "\nscene " + s.name + ": " + std::to_string(s.plans()) + " plans after " + std::to_string(m.warmup) +
         " warm-up";
    if (!s.blocks.empty()) o += ", in " + std::to_string(s.blocks.size()) + " blocks";
    if (m.deadline_ms > 0)
      o += ", deadline " + format("%g", m.deadline_ms) + " ms: " + std::to_string(s.deadline_misses) + " misses";
    o += "\n";
    char line[256];
    std::snprintf(line, sizeof line, "  %-13s %8s %9s %9s %9s %9s %9s %9s %9s %8s %6s\n", "phase [ms]", "n", "min",
                  "p50", "p90", "p99", "max", "mean", "stddev", "GFLOP", "peak");
    o += line;
    for (const auto& p : s.phases) {
      const Stats st = stats::summarize(p.samples_ms);
      const double frac = peak_fraction(p, m.plan_peak_gflops());
      const std::string gf = p.gflop > 0 ? format("%.3f", p.gflop) : "-";
      const std::string pk = frac > 0 ? format("%.2f", frac) : "-";
      std::snprintf(line, sizeof line, "  %-13s %8zu %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %8s %6s\n",
                    p.name.c_str(), st.n, st.min, st.p50, st.p90, st.p99, st.max, st.mean, st.stddev, gf.c_str(),
                    pk.c_str());
      o += line;
    }
  }
  return o;
}

// ---- the latency picture -------------------------------------------------------

std::string latency_svg(const Report& head, const Report* base, const SvgVerdict* verdict, double deadline_ms) {
  if (!(deadline_ms > 0)) deadline_ms = head.meta.deadline_ms;
  // Phases in the head's order (the base's extra ones are left out).
  std::vector<std::string> phases;
  for (const auto& s : head.scenes)
    for (const auto& p : s.phases)
      if (std::find(phases.begin(), phases.end(), p.name) == phases.end()) phases.push_back(p.name);
  const int cols = 2, rows = int(phases.size() + 1) / cols;
  const double pw = 440, ph = 220, top = verdict ? 110 : 92, left = 10;
  svg::Document doc(left * 2 + cols * pw, top + rows * ph + 10);
  doc.title("dfp-bench latency: " + head.meta.signature);
  doc.text(left + 4, 20, "dfp-bench latency per phase (percentile plot, tail scale)", 15);
  doc.text(left + 4, 38,
           "head: " + head.meta.commit + "  " + head.meta.signature + "  " + head.meta.isa + ", " +
               std::to_string(head.meta.threads) + " threads, " + head.meta.pinning,
           11);
  doc.text(left + 4, 52, head.meta.cpu + "  " + head.meta.date, 11);
  if (base)
    doc.text(left + 4, 66, "base (dashed): " + base->meta.commit + "  " + base->meta.signature + "  " + base->meta.date,
             11);
  if (verdict) {
    doc.begin_group("verdict");
    doc.text(left + 4, 100, verdict->text, 13, "start", verdict->regression ? "#c0392b" : "#1e8449");
    doc.end_group();
  }
  // Legend: one colour per scene, dashed = base, red = the deadline.
  double lx = left + 4;
  for (std::size_t i = 0; i < head.scenes.size(); ++i) {
    doc.line(lx, 80, lx + 24, 80, {svg::colour(int(i)), "none", 2});
    doc.text(lx + 28, 84, head.scenes[i].name, 11);
    lx += 40 + 7.0 * double(head.scenes[i].name.size());
    if (base) {
      doc.line(lx, 80, lx + 24, 80, {svg::colour(int(i)), "none", 1.5, -1, "5 3"});
      doc.text(lx + 28, 84, "base", 11);
      lx += 70;
    }
  }
  const svg::Style deadline_style{"#c0392b", "none", 1.5, -1, "8 3 2 3"};
  if (deadline_ms > 0) {
    doc.line(lx, 80, lx + 24, 80, deadline_style);
    doc.text(lx + 28, 84, "deadline " + format("%g", deadline_ms) + " ms", 11);
  }
  auto sorted = [](const Phase* p) {
    std::vector<double> v = p ? p->samples_ms : std::vector<double>{};
    std::sort(v.begin(), v.end());
    return v;
  };
  for (std::size_t k = 0; k < phases.size(); ++k) {
    const double x0 = left + double(k % cols) * pw, y0 = top + double(k / cols) * ph;
    const bool with_deadline = deadline_ms > 0 && phases[k] == "plan";
    svg::Frame f;
    f.left = x0 + 58, f.top = y0 + 22, f.width = pw - 80, f.height = ph - 62;
    // The y range covers every line of the panel (and the deadline).
    double lo = 1e300, hi = -1e300;
    std::vector<std::pair<std::vector<double>, svg::Style>> lines;
    for (std::size_t i = 0; i < head.scenes.size(); ++i) {
      if (base)
        for (const auto& bs : base->scenes)
          if (bs.name == head.scenes[i].name)
            lines.push_back({sorted(bs.find(phases[k])), {svg::colour(int(i)), "none", 1.5, -1, "5 3"}});
      lines.push_back({sorted(head.scenes[i].find(phases[k])), {svg::colour(int(i)), "none", 2}});
    }
    for (const auto& [v, st] : lines)
      if (!v.empty()) lo = std::min(lo, v.front()), hi = std::max(hi, v.back());
    if (with_deadline) lo = std::min(lo, deadline_ms), hi = std::max(hi, deadline_ms);
    if (!(hi >= lo)) lo = 0, hi = 1;
    if (hi - lo < 1e-6) lo -= 0.001, hi += 0.001;
    const double pad = (hi - lo) * 0.05;
    // x is the tail scale -log10(1 - q) of the quantile q (HdrHistogram's
    // percentile plot): p50 at 0.3, p90 at 1, p99 at 2, the maximum of n
    // samples at log10(n), so the tail gets as much room as the body.
    std::size_t nmax = 2;
    for (const auto& [v, st] : lines) nmax = std::max(nmax, v.size());
    f.x0 = 0, f.x1 = std::log10(double(nmax)), f.y0 = std::max(0.0, lo - pad), f.y1 = hi + pad;
    doc.begin_group("phase-" + phases[k]);
    doc.rect(f.left, f.top, f.width, f.height, {"#999", "#fafafa", 1});
    doc.text(x0 + pw / 2, y0 + 14, phases[k] + " [ms]", 13, "middle");
    for (double t : svg::ticks(f.y0, f.y1, 4)) {
      doc.line(f.left, f.py(t), f.left + f.width, f.py(t), {"#e0e0e0", "none", 1});
      doc.text(f.left - 4, f.py(t) + 4, format("%.4g", t), 10, "end");
    }
    const std::pair<double, const char*> xt[] = {{0.0, "min"}, {0.30103, "p50"}, {1.0, "p90"}, {2.0, "p99"},
                                                 {3.0, "p99.9"}, {4.0, "p99.99"}};
    for (const auto& [x, label] : xt) {
      if (x > f.x1 - 0.15 && x != 0) continue;  // leave room for "max"
      doc.line(f.px(x), f.top, f.px(x), f.top + f.height, {"#e0e0e0", "none", 1});
      doc.text(f.px(x), f.top + f.height + 13, label, 10, "middle");
    }
    doc.text(f.px(f.x1), f.top + f.height + 13, "max", 10, "middle");
    for (const auto& [v, st] : lines) {
      if (v.empty()) continue;
      // 120 points evenly spaced on the tail scale of this line (its max at log10(n)).
      std::vector<std::pair<double, double>> pts;
      const double xend = std::log10(double(std::max<std::size_t>(v.size(), 2)));
      for (int i = 0; i < 120; ++i) {
        const double x = xend * i / 119, q = i == 119 ? 1.0 : 1 - std::pow(10.0, -x);
        pts.push_back({f.px(x), f.py(stats::percentile(v, 100 * q))});
      }
      doc.polyline(pts, st);
    }
    if (with_deadline) {
      doc.begin_group("deadline");
      doc.line(f.left, f.py(deadline_ms), f.left + f.width, f.py(deadline_ms), deadline_style);
      doc.text(f.left + 4, f.py(deadline_ms) - 4, "deadline " + format("%g", deadline_ms) + " ms", 10, "start",
               "#c0392b");
      doc.end_group();
    }
    doc.end_group();
  }
  return doc.str();
}

}  // namespace dfp::bench
