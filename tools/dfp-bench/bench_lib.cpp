#include "tools/dfp-bench/bench_lib.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "model/io/error.h"
#include "tools/common/svg.h"
#include "tools/dfp-bench/version.h"  // generated: DFP_BENCH_COMMIT

namespace dfp::bench {

using nlohmann::json;

// ---- statistics ------------------------------------------------------------

double percentile(const std::vector<double>& s, double p) {
  if (s.empty()) return 0;
  const double pos = std::clamp(p, 0.0, 100.0) / 100.0 * double(s.size() - 1);
  const std::size_t i = std::size_t(pos);
  if (i + 1 >= s.size()) return s.back();
  return s[i] + (pos - double(i)) * (s[i + 1] - s[i]);
}

Stats summarize(std::vector<double> v) {
  Stats st;
  st.n = v.size();
  if (v.empty()) return st;
  std::sort(v.begin(), v.end());
  st.min = v.front();
  st.max = v.back();
  st.p50 = percentile(v, 50);
  st.p90 = percentile(v, 90);
  st.p99 = percentile(v, 99);
  double sum = 0;
  for (double x : v) sum += x;
  st.mean = sum / double(v.size());
  double ss = 0;
  for (double x : v) ss += (x - st.mean) * (x - st.mean);
  st.stddev = v.size() > 1 ? std::sqrt(ss / double(v.size() - 1)) : 0;
  return st;
}

const Phase* SceneRun::find(const std::string& phase) const {
  for (const auto& p : phases)
    if (p.name == phase) return &p;
  return nullptr;
}

// ---- recording ---------------------------------------------------------------

Recorder::Recorder(std::string scene, long runs, int calls_per_plan) {
  run_.name = std::move(scene);
  for (const char* name : kPhases) {
    Phase p;
    p.name = name;
    p.samples_ms.reserve(std::size_t(runs) * (p.name == "denoiser" ? std::size_t(calls_per_plan) : 1));
    run_.phases.push_back(std::move(p));
  }
}

void Recorder::add(const PhaseTimes& t, double wall_ms) {
  double sum = 0;
  for (int i = 0; i < t.calls; ++i) sum += t.denoiser[i];
  // kPhases order.
  run_.phases[0].samples_ms.push_back(wall_ms);
  run_.phases[1].samples_ms.push_back(t.normalise);
  run_.phases[2].samples_ms.push_back(t.encoder);
  run_.phases[3].samples_ms.push_back(t.caches);
  for (int i = 0; i < t.calls; ++i) run_.phases[4].samples_ms.push_back(t.denoiser[i]);
  run_.phases[5].samples_ms.push_back(sum);
  run_.phases[6].samples_ms.push_back(t.solver);
  run_.phases[7].samples_ms.push_back(t.stitch);
}

SceneRun Recorder::finish(double deadline_ms) {
  if (deadline_ms > 0) {
    run_.deadline_misses = 0;
    for (double ms : run_.phases[0].samples_ms) run_.deadline_misses += ms > deadline_ms;
  }
  return std::move(run_);
}

// ---- facts -------------------------------------------------------------------

std::string build_commit() { return DFP_BENCH_COMMIT; }

std::string cpu_model(const std::string& text) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) != 0) continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string v = line.substr(colon + 1);
    const auto b = v.find_first_not_of(" \t"), e = v.find_last_not_of(" \t\r");
    if (b != std::string::npos) return v.substr(b, e - b + 1);
  }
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

json phase_json(const Phase& p, const SceneRun& s) {
  const Stats st = summarize(p.samples_ms);
  json j = {{"samples", st.n},         {"min_ms", round_ms(st.min)},   {"p50_ms", round_ms(st.p50)},
            {"p90_ms", round_ms(st.p90)}, {"p99_ms", round_ms(st.p99)},   {"max_ms", round_ms(st.max)},
            {"mean_ms", round_ms(st.mean)}, {"stddev_ms", round_ms(st.stddev)}};
  if (p.name == "plan" && s.deadline_misses >= 0) j["deadline_misses"] = s.deadline_misses;
  json samples = json::array();
  for (double v : p.samples_ms) samples.push_back(round_ms(v));
  j["samples_ms"] = std::move(samples);
  return j;
}

json phases_json(const SceneRun& s) {
  json j = json::object();
  for (const auto& p : s.phases) j[p.name] = phase_json(p, s);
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

SceneRun scene_from_json(const json& phases, const std::string& name, const std::string& what) {
  if (!phases.is_object()) throw Error(what + ": 'phases' is not an object");
  SceneRun s;
  s.name = name;
  // Known phases in report order, then any others (a newer tool's) in file order.
  std::vector<std::string> order(std::begin(kPhases), std::end(kPhases));
  for (const auto& [k, v] : phases.items())
    if (std::find(order.begin(), order.end(), k) == order.end()) order.push_back(k);
  for (const auto& k : order) {
    if (!phases.contains(k)) continue;
    const json& pj = phases.at(k);
    Phase p;
    p.name = k;
    p.samples_ms = field<std::vector<double>>(pj, "samples_ms", what + ": phase '" + k + "'");
    if (k == "plan" && pj.contains("deadline_misses")) s.deadline_misses = field<long>(pj, "deadline_misses", what);
    s.phases.push_back(std::move(p));
  }
  return s;
}

}  // namespace

json to_json(const Report& r) {
  const Meta& m = r.meta;
  json meta = {{"tool", m.tool},       {"commit", m.commit},   {"signature", m.signature},
               {"architecture", m.architecture}, {"model", m.model}, {"cpu", m.cpu},
               {"isa", m.isa},         {"threads", m.threads}, {"pinning", m.pinning},
               {"date", m.date},       {"runs", m.runs},       {"warmup", m.warmup},
               {"steps", m.steps},     {"seed", m.seed}};
  meta["deadline_ms"] = m.deadline_ms > 0 ? json(m.deadline_ms) : json(nullptr);
  meta["scene"] = r.scenes.empty() ? "" : r.scenes[0].name;
  json j = {{"schema", "dfp-bench/1"}, {"meta", meta}};
  j["phases"] = r.scenes.empty() ? json::object() : phases_json(r.scenes[0]);
  json others = json::array();
  for (std::size_t i = 1; i < r.scenes.size(); ++i)
    others.push_back({{"name", r.scenes[i].name}, {"phases", phases_json(r.scenes[i])}});
  j["other_scenes"] = std::move(others);
  return j;
}

Report from_json(const json& j, const std::string& what) {
  Report r;
  if (!j.is_object()) throw Error(what + ": not a JSON object");
  const json& m = j.contains("meta") ? j.at("meta") : throw Error(what + ": missing field 'meta'");
  const std::string w = what + ": meta";
  auto str = [&](const char* k, std::string dflt) {
    return m.contains(k) && m.at(k).is_string() ? m.at(k).get<std::string>() : dflt;
  };
  r.meta.tool = str("tool", "dfp-bench");
  r.meta.commit = str("commit", "unknown");
  r.meta.signature = field<std::string>(m, "signature", w);
  r.meta.architecture = str("architecture", "");
  r.meta.model = str("model", "");
  r.meta.cpu = str("cpu", "unknown");
  r.meta.isa = str("isa", "");
  r.meta.pinning = str("pinning", "not pinned");
  r.meta.date = str("date", "");
  r.meta.threads = m.contains("threads") ? field<int>(m, "threads", w) : 0;
  r.meta.runs = m.contains("runs") ? field<long>(m, "runs", w) : 0;
  r.meta.warmup = m.contains("warmup") ? field<long>(m, "warmup", w) : 0;
  r.meta.steps = m.contains("steps") ? field<int>(m, "steps", w) : 0;
  r.meta.seed = m.contains("seed") ? field<std::uint64_t>(m, "seed", w) : 0;
  r.meta.deadline_ms = m.contains("deadline_ms") && m.at("deadline_ms").is_number() ? m.at("deadline_ms").get<double>() : 0;
  if (!j.contains("phases")) throw Error(what + ": missing field 'phases'");
  r.scenes.push_back(scene_from_json(j.at("phases"), str("scene", "scene"), what));
  if (j.contains("other_scenes")) {
    if (!j.at("other_scenes").is_array()) throw Error(what + ": 'other_scenes' is not an array");
    for (const auto& s : j.at("other_scenes"))
      r.scenes.push_back(scene_from_json(s.contains("phases") ? s.at("phases") : json(),
                                         field<std::string>(s, "name", what + ": other_scenes"), what));
  }
  return r;
}

void save_json(const Report& r, const std::string& path) {
  std::ofstream f(path);
  f << to_json(r).dump(1) << "\n";
  if (!f) throw Error(path + ": write failed");
}

Report load_json(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot open the report");
  json j;
  try {
    j = json::parse(f);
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

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

std::string to_csv(const Report& r) {
  const Meta& m = r.meta;
  std::string o = std::string(kCsvHeader) + "\n";
  for (const auto& s : r.scenes)
    for (const auto& p : s.phases) {
      const Stats st = summarize(p.samples_ms);
      std::vector<std::string> row = {csv_field(s.name), csv_field(p.name), std::to_string(st.n)};
      for (double v : {st.min, st.p50, st.p90, st.p99, st.max, st.mean, st.stddev}) row.push_back(fmt("%.4f", v));
      row.push_back(m.deadline_ms > 0 ? fmt("%g", m.deadline_ms) : std::string());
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

namespace {

std::string meta_lines(const Meta& m) {
  std::string o = "commit " + m.commit + "  date " + m.date + "\n";
  o += "model " + m.signature + (m.model.empty() ? "" : " (" + m.model + ")") + "\n";
  o += "cpu " + m.cpu + "  isa " + m.isa + "  threads " + std::to_string(m.threads) + ", " + m.pinning + "\n";
  return o;
}

}  // namespace

std::string table(const Report& r) {
  const Meta& m = r.meta;
  std::string o = meta_lines(m);
  for (const auto& s : r.scenes) {
    o += "\nscene " + s.name + ": " + std::to_string(m.runs) + " plans after " + std::to_string(m.warmup) +
         " warm-up";
    if (m.deadline_ms > 0)
      o += ", deadline " + fmt("%g", m.deadline_ms) + " ms: " + std::to_string(s.deadline_misses) + " misses";
    o += "\n";
    char line[256];
    std::snprintf(line, sizeof line, "  %-13s %8s %9s %9s %9s %9s %9s %9s %9s\n", "phase [ms]", "n", "min", "p50",
                  "p90", "p99", "max", "mean", "stddev");
    o += line;
    for (const auto& p : s.phases) {
      const Stats st = summarize(p.samples_ms);
      std::snprintf(line, sizeof line, "  %-13s %8zu %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f\n", p.name.c_str(),
                    st.n, st.min, st.p50, st.p90, st.p99, st.max, st.mean, st.stddev);
      o += line;
    }
  }
  return o;
}

// ---- comparison --------------------------------------------------------------

namespace {

struct SplitMix64 {
  std::uint64_t s;
  std::uint64_t operator()() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
};

// Median of v (reordered), the same definition as percentile(., 50).
double median_inplace(std::vector<double>& v) {
  const std::size_t n = v.size(), h = n / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(h), v.end());
  const double upper = v[h];
  if (n % 2) return upper;
  return 0.5 * (*std::max_element(v.begin(), v.begin() + std::ptrdiff_t(h)) + upper);
}

double resampled_median(const std::vector<double>& v, std::vector<double>& scratch, SplitMix64& rng) {
  scratch.resize(v.size());
  for (auto& x : scratch) x = v[rng() % v.size()];
  return median_inplace(scratch);
}

}  // namespace

Interval median_ratio(const std::vector<double>& base, const std::vector<double>& head, int resamples,
                      double confidence, std::uint64_t seed) {
  Interval iv;
  if (base.empty() || head.empty()) return iv;
  std::vector<double> b = base, h = head;
  const double mb = median_inplace(b), mh = median_inplace(h);
  iv.ratio = mb > 0 ? mh / mb : 1;
  iv.lo = iv.hi = iv.ratio;
  if (resamples < 1 || mb <= 0) return iv;
  SplitMix64 rng{seed};
  std::vector<double> ratios;
  ratios.reserve(std::size_t(resamples));
  for (int i = 0; i < resamples; ++i) {
    const double rb = resampled_median(base, b, rng);
    const double rh = resampled_median(head, h, rng);
    ratios.push_back(rb > 0 ? rh / rb : iv.ratio);
  }
  std::sort(ratios.begin(), ratios.end());
  const double tail = (1 - confidence) / 2 * 100;
  iv.lo = percentile(ratios, tail);
  iv.hi = percentile(ratios, 100 - tail);
  return iv;
}

bool Comparison::regression() const {
  for (const auto& p : phases)
    if (p.regression) return true;
  return false;
}

Comparison compare(const Report& base, const Report& head, const CompareOptions& o) {
  Comparison c;
  if (base.meta.signature != head.meta.signature)
    c.notes.push_back("different models: base " + base.meta.signature + ", head " + head.meta.signature);
  if (base.meta.cpu != head.meta.cpu)
    c.notes.push_back("different CPUs: base '" + base.meta.cpu + "', head '" + head.meta.cpu + "'");
  if (base.meta.isa != head.meta.isa)
    c.notes.push_back("different ISA paths: base " + base.meta.isa + ", head " + head.meta.isa);
  if (base.meta.threads != head.meta.threads)
    c.notes.push_back("different thread counts: base " + std::to_string(base.meta.threads) + ", head " +
                      std::to_string(head.meta.threads));
  if (base.meta.pinning != head.meta.pinning)
    c.notes.push_back("different pinning: base " + base.meta.pinning + ", head " + head.meta.pinning);
  std::uint64_t k = 0;
  for (const auto& hs : head.scenes) {
    const SceneRun* bs = nullptr;
    for (const auto& s : base.scenes)
      if (s.name == hs.name) bs = &s;
    if (!bs) {
      c.notes.push_back("scene " + hs.name + " only in head: not compared");
      continue;
    }
    for (const auto& hp : hs.phases) {
      const Phase* bp = bs->find(hp.name);
      if (!bp || bp->samples_ms.empty() || hp.samples_ms.empty()) {
        c.notes.push_back("scene " + hs.name + " phase " + hp.name + " missing or empty in one report: not compared");
        continue;
      }
      PhaseDiff d;
      d.scene = hs.name;
      d.phase = hp.name;
      d.base = summarize(bp->samples_ms);
      d.head = summarize(hp.samples_ms);
      // One stream per phase, so adding a phase does not change the others' verdicts.
      d.ratio = median_ratio(bp->samples_ms, hp.samples_ms, o.resamples, o.confidence, o.seed + 0x1000 * ++k);
      const bool big = std::abs(d.head.p50 - d.base.p50) >= o.min_delta_ms;
      d.gated = o.gate.empty() || std::find(o.gate.begin(), o.gate.end(), d.phase) != o.gate.end();
      d.slower = big && d.ratio.lo > 1 + o.threshold;
      d.regression = d.gated && d.slower;
      d.improvement = big && d.ratio.hi < 1 - o.threshold;
      c.phases.push_back(std::move(d));
    }
    for (const auto& bp : bs->phases)
      if (!hs.find(bp.name)) c.notes.push_back("scene " + hs.name + " phase " + bp.name + " only in base: not compared");
  }
  for (const auto& bs : base.scenes) {
    bool found = false;
    for (const auto& hs : head.scenes) found = found || hs.name == bs.name;
    if (!found) c.notes.push_back("scene " + bs.name + " only in base: not compared");
  }
  return c;
}

std::string compare_table(const Comparison& c, const Report& base, const Report& head, const CompareOptions& o) {
  std::string out = "base: " + meta_lines(base.meta) + "head: " + meta_lines(head.meta);
  for (const auto& n : c.notes) out += "note: " + n + "\n";
  char line[320];
  std::string scene;
  for (const auto& d : c.phases) {
    if (d.scene != scene) {
      scene = d.scene;
      out += "\nscene " + scene + "  (median ratio head/base, " + fmt("%g", o.confidence * 100) +
             "% bootstrap interval, " + std::to_string(o.resamples) + " resamples; threshold " +
             fmt("%g", o.threshold * 100) + "%";
      if (!o.gate.empty()) {
        out += "; gate:";
        for (const auto& g : o.gate) out += " " + g;
      }
      out += ")\n";
      std::snprintf(line, sizeof line, "  %-13s %9s %9s %9s | %9s %9s %9s | %7s %17s  %s\n", "phase [ms]", "base p50",
                    "p90", "p99", "head p50", "p90", "p99", "ratio", "interval", "verdict");
      out += line;
    }
    std::string verdict = "ok";
    if (d.regression)
      verdict = "REGRESSION (" + fmt("%+.1f", (d.ratio.ratio - 1) * 100) + "%)";
    else if (d.slower)
      verdict = "slower (" + fmt("%+.1f", (d.ratio.ratio - 1) * 100) + "%, not gated)";
    else if (d.improvement)
      verdict = "faster (" + fmt("%+.1f", (d.ratio.ratio - 1) * 100) + "%)";
    char iv[64];
    std::snprintf(iv, sizeof iv, "[%.3f, %.3f]", d.ratio.lo, d.ratio.hi);
    std::snprintf(line, sizeof line, "  %-13s %9.3f %9.3f %9.3f | %9.3f %9.3f %9.3f | %7.3f %17s  %s\n",
                  d.phase.c_str(), d.base.p50, d.base.p90, d.base.p99, d.head.p50, d.head.p90, d.head.p99,
                  d.ratio.ratio, iv, verdict.c_str());
    out += line;
  }
  out += c.regression() ? "\nREGRESSION: at least one phase is slower than the threshold allows\n"
                        : "\nno regression beyond the threshold\n";
  return out;
}

// ---- the latency picture -------------------------------------------------------

std::string latency_svg(const Report& head, const Report* base) {
  // Phases in the head's order (the base's extra ones are left out).
  std::vector<std::string> phases;
  for (const auto& s : head.scenes)
    for (const auto& p : s.phases)
      if (std::find(phases.begin(), phases.end(), p.name) == phases.end()) phases.push_back(p.name);
  const int cols = 2, rows = int(phases.size() + 1) / cols;
  const double pw = 440, ph = 220, top = 92, left = 10;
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
  // Legend: one colour per scene, dashed = base.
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
  auto sorted = [](const Phase* p) {
    std::vector<double> v = p ? p->samples_ms : std::vector<double>{};
    std::sort(v.begin(), v.end());
    return v;
  };
  for (std::size_t k = 0; k < phases.size(); ++k) {
    const double x0 = left + double(k % cols) * pw, y0 = top + double(k / cols) * ph;
    svg::Frame f;
    f.left = x0 + 58, f.top = y0 + 22, f.width = pw - 80, f.height = ph - 62;
    // The y range covers every line of the panel.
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
      doc.text(f.left - 4, f.py(t) + 4, fmt("%.4g", t), 10, "end");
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
        pts.push_back({f.px(x), f.py(percentile(v, 100 * q))});
      }
      doc.polyline(pts, st);
    }
    doc.end_group();
  }
  return doc.str();
}

}  // namespace dfp::bench
