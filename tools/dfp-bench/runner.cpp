#include "tools/dfp-bench/runner.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bench/kernels/fma-peak-probes.h"
#include "kernels/kernels.h"
#include <dfp/error.h>
#include "runtime/core/flops.h"

namespace dfp::bench {

using nlohmann::json;

namespace {

std::string base_name(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

std::vector<std::string> RunOptions::flags() const {
  std::vector<std::string> f = {"--model", model, "--threads", std::to_string(threads), "--seed", std::to_string(seed)};
  if (!pin) f.push_back("--no-pin");
  if (!cores.empty()) {
    std::string c;
    for (int x : cores) c += (c.empty() ? "" : ",") + std::to_string(x);
    f.insert(f.end(), {"--cores", c});
  }
  if (steps) f.insert(f.end(), {"--steps", std::to_string(*steps)});
  if (cfg_weight) f.insert(f.end(), {"--w", format("%.9g", double(*cfg_weight))});
  if (!worst_case) f.push_back("--no-worst-case");
  if (kernels != KernelPath::automatic) f.insert(f.end(), {"--kernels", kernels == KernelPath::generic ? "generic" : "generated"});
  for (const auto& s : scenes) f.insert(f.end(), {"--scene", s});
  for (const auto& g : guides) f.insert(f.end(), {"--guide", g});
  if (candidates > 0) f.insert(f.end(), {"--candidates", std::to_string(candidates)});
  return f;
}

// ---- one side ------------------------------------------------------------------

Bench::Bench(const RunOptions& o) : o_(o) {
  model_ = Model::load(o.model);
  const Config& c = model_->config();
  if (o.worst_case) {
    scenes_.push_back(Scene::worst_case(c));
    names_.push_back("worst-case");
  }
  for (const auto& path : o.scenes) {
    std::string name = base_name(path);
    for (const auto& n : names_)
      if (n == name) name += '#' + std::to_string(names_.size());
    scenes_.push_back(Scene::from_npz(path, c));
    names_.push_back(name);
  }
  if (scenes_.empty()) throw std::invalid_argument("no scene: --no-worst-case needs at least one --scene");
  PlannerOptions po;
  po.threads = o.threads;
  po.pin = o.pin;
  po.pin_caller = o.pin;  // the measuring thread too, as the stored baselines ran
  po.cores = o.cores;
  po.kernels = o.kernels;
  po.max_candidates = std::max(o.candidates, 1);  // --candidates K: their buffers made with the planner
  planner_ = std::make_unique<Planner>(model_, po);
  opt_.seed = o.seed;
  opt_.steps = o.steps;
  opt_.cfg_weight = o.cfg_weight;
  opt_.profile = &times_;
  for (const auto& g : o.guides) {
    guides_.push_back(make_guidance(g));
    opt_.guidance.push_back(guides_.back().get());
  }
}

void Bench::plan_once(const Scene& s) {
  if (o_.candidates > 0)
    planner_->plan_candidates(s, o_.candidates, opt_, cands_);
  else
    planner_->plan(s, opt_, plan_);
}

Bench::~Bench() = default;

Meta Bench::meta() const {
  const Config& c = model_->config();
  Meta m;
  m.commit = build_commit();
  m.signature = c.signature();
  m.architecture = arch_name(c.arch);
  m.model = o_.model;
  m.cpu = cpu_model();
  m.isa = kernels::isa_name(kernels::active_isa());
  m.threads = planner_->threads();
  m.pinning = pinning_of(*planner_);
  m.kernels = planner_->kernel_path();
  m.precision = model_->precision();
  m.bf16_path = model_->bf16_path();
  m.fp16_path = model_->fp16_path();
  m.fma_peak_gflops = peak_gflops_;
  m.bf16_peak_gflops = bf16_peak_gflops_;
  m.date = utc_now();
  m.steps = opt_.steps.value_or(c.sampler.steps);
  m.seed = opt_.seed;
  return m;
}

double Bench::probe_peak() {
  peak_gflops_ = kernels::bench::fma_peak_gflops(kernels::active_isa(), planner_->threads(), planner_->cores());
  // A bf16 model on avx512bf16: its plan's peak_fraction is against VDPBF16PS's peak.
  if (std::string(model_->bf16_path()) == "avx512bf16")
    bf16_peak_gflops_ = kernels::bench::bf16_peak_gflops(planner_->threads(), planner_->cores());
  return peak_gflops_;
}

void Bench::warmup(std::size_t scene, long plans) {
  for (long i = 0; i < plans; ++i) plan_once(scenes_.at(scene));
}

SceneRun Bench::run(std::size_t scene, long plans, double deadline_ms, cli::Progress* progress, long* done) {
  const Scene& s = scenes_.at(scene);
  Recorder rec(names_[scene], plans, opt_.steps.value_or(model_->config().sampler.steps) + 1);
  for (long i = 0; i < plans; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    plan_once(s);
    const auto t1 = std::chrono::steady_clock::now();
    rec.add(times_, std::chrono::duration<double, std::milli>(t1 - t0).count());
    if (progress && done) progress->update(names_[scene], ++*done);
  }
  SceneRun r = rec.finish(deadline_ms);
  // The work of each phase (runtime/core/flops.h; its fields are the phases' names).
  // With --candidates K: one encoding, K times every other phase (the
  // per-plan caches counted once).
  PhaseFlops f = plan_flops(model_->config(), s, opt_);
  if (o_.candidates > 1) {
    f.solver *= o_.candidates, f.stitch *= o_.candidates;
    f.denoiser *= o_.candidates;  // denoiser call k: the sum of the K candidates' call k
  }
  for (Phase& p : r.phases) {
    if (p.name == "plan") p.gflop = f.plan() / 1e9;
#define DFP_PLAN_PHASE(ph, what) \
  if (p.name == #ph) p.gflop = f.ph / 1e9;
#define DFP_CALL_PHASE(ph, what)                    \
  if (p.name == #ph) p.gflop = f.ph / 1e9;          \
  if (p.name == #ph "_sum") p.gflop = f.calls * f.ph / 1e9;
#include <dfp/phases.inc>
  }
  return r;
}

// ---- serving a coordinator -----------------------------------------------------------

namespace {

// One line of `in` without its newline; false at the end of input.
bool read_line(std::FILE* in, std::string& line) {
  line.clear();
  for (int c; (c = std::fgetc(in)) != EOF;) {
    if (c == '\n') return true;
    line += char(c);
  }
  return !line.empty();
}

void put_line(std::FILE* out, const json& j) {
  const std::string s = j.dump() + "\n";
  if (std::fwrite(s.data(), 1, s.size(), out) != s.size() || std::fflush(out) != 0)
    throw Error("--serve: cannot write to the coordinator");
}

}  // namespace

int serve(const RunOptions& o, std::FILE* in, std::FILE* out) {
  try {
    Bench bench(o);
    put_line(out, {{"meta", meta_json(bench.meta())},
                   {"scenes", bench.scene_names()},
                   {"commands", {"warmup", "run", "peak"}}});
    for (std::string line; read_line(in, line);) {
      std::istringstream cmd(line);
      std::string verb;
      long scene = -1, n = -1;
      cmd >> verb >> scene >> n;
      if (verb.empty()) continue;
      if (!cmd || scene < 0 || std::size_t(scene) >= bench.scene_names().size() || n < 1 ||
          (verb != "warmup" && verb != "run" && verb != "peak"))
        throw Error("--serve: bad command '" + line + "'");
      if (verb == "peak") {
        const double fma = bench.probe_peak();
        put_line(out, {{"fma_peak_gflops", fma}, {"bf16_peak_gflops", bench.meta().bf16_peak_gflops}});
      } else if (verb == "warmup") {
        bench.warmup(std::size_t(scene), n);
        put_line(out, {{"ok", true}});
      } else {
        const SceneRun r = bench.run(std::size_t(scene), n, 0);
        json samples = json::object(), gflop = json::object();
        for (const auto& p : r.phases) {
          samples[p.name] = p.samples_ms;
          if (p.gflop > 0) gflop[p.name] = p.gflop;
        }
        put_line(out, {{"samples", samples}, {"gflop", gflop}});
      }
    }
    return 0;
  } catch (const std::exception& e) {
    try {
      put_line(out, {{"error", e.what()}});
    } catch (const std::exception&) {
    }
    return 2;
  }
}

// ---- interleaving two children --------------------------------------------------------

namespace {

// A `bin --serve ...` child with a pipe each way.
class Child {
 public:
  Child(std::string label, const Side& side) : label_(std::move(label)), bin_(side.bin) {
    int to[2], from[2];
    if (pipe2(to, O_CLOEXEC) != 0 || pipe2(from, O_CLOEXEC) != 0)
      throw Error(label_ + ": pipe: " + std::strerror(errno));
    std::vector<std::string> args = {bin_, "--serve"};
    for (auto& f : side.run.flags()) args.push_back(f);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_ = fork();
    if (pid_ < 0) throw Error(label_ + ": fork: " + std::strerror(errno));
    if (pid_ == 0) {  // the child: stdin from `to`, stdout to `from`
      dup2(to[0], 0);
      dup2(from[1], 1);
      execv(bin_.c_str(), argv.data());
      const std::string msg = "{\"error\": \"cannot run " + bin_ + ": " + std::strerror(errno) + "\"}\n";
      (void)!write(1, msg.data(), msg.size());
      _exit(127);
    }
    close(to[0]);
    close(from[1]);
    in_ = fdopen(to[1], "w");
    out_ = fdopen(from[0], "r");
    if (!in_ || !out_) throw Error(label_ + ": fdopen: " + std::strerror(errno));
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    if (in_) std::fclose(in_);  // end of input: the child returns
    if (out_) std::fclose(out_);
    int status = 0;
    if (pid_ > 0) waitpid(pid_, &status, 0);
  }

  json ask(const std::string& command) {
    if (!command.empty() && (std::fputs((command + "\n").c_str(), in_) < 0 || std::fflush(in_) != 0))
      throw Error(label_ + " (" + bin_ + "): it stopped taking commands");
    std::string line;
    if (!read_line(out_, line))
      throw Error(label_ + " (" + bin_ + "): it ended without an answer (does it know --serve? see its stderr)");
    json j;
    try {
      j = json::parse(line);
    } catch (const json::exception& e) {
      throw Error(label_ + " (" + bin_ + "): not a --serve answer: " + line.substr(0, 200));
    }
    if (j.contains("error")) throw Error(label_ + " (" + bin_ + "): " + j.at("error").get<std::string>());
    return j;
  }
  const std::string& label() const { return label_; }

 private:
  std::string label_, bin_;
  pid_t pid_ = -1;
  std::FILE* in_ = nullptr;
  std::FILE* out_ = nullptr;
};

SceneRun block_from_json(const json& j, const std::string& scene, const std::string& what) {
  if (!j.contains("samples") || !j.at("samples").is_object()) throw Error(what + ": an answer without samples");
  json phases = json::object();
  for (const auto& [k, v] : j.at("samples").items()) {
    phases[k] = {{"samples_ms", v}};
    if (j.contains("gflop") && j.at("gflop").is_object() && j.at("gflop").contains(k)) phases[k]["gflop"] = j.at("gflop").at(k);
  }
  return scene_from_json(phases, scene, what);
}

}  // namespace

std::pair<Report, Report> run_interleaved(const Side& base_side, const Side& head_side, const InterleaveOptions& o) {
  // A child that died must not kill the coordinator on its next write.
  std::signal(SIGPIPE, SIG_IGN);
  Child base("base", base_side), head("head", head_side);
  Child* sides[2] = {&base, &head};
  Report reports[2];
  std::vector<std::string> names[2];
  bool knows_peak[2] = {false, false};
  for (int s = 0; s < 2; ++s) {
    const json hello = sides[s]->ask("");
    reports[s].meta = meta_from_json(hello.at("meta"), sides[s]->label() + " hello");
    names[s] = hello.at("scenes").get<std::vector<std::string>>();
    // A dfp-bench from before "peak" has no "commands": its peak stays unknown.
    if (hello.contains("commands") && hello.at("commands").is_array())
      for (const auto& cmd : hello.at("commands")) knows_peak[s] = knows_peak[s] || cmd == "peak";
  }
  if (names[0] != names[1]) throw Error("base and head have different scenes");
  // The FMA peak, one side at a time (two probes at once would halve each).
  for (int s = 0; s < 2; ++s) {
    if (!knows_peak[s]) continue;
    const json a = sides[s]->ask("peak 0 1");
    if (a.contains("fma_peak_gflops") && a.at("fma_peak_gflops").is_number())
      reports[s].meta.fma_peak_gflops = a.at("fma_peak_gflops").get<double>();
    if (a.contains("bf16_peak_gflops") && a.at("bf16_peak_gflops").is_number())
      reports[s].meta.bf16_peak_gflops = a.at("bf16_peak_gflops").get<double>();
  }
  const std::string id = utc_now() + "/" + std::to_string(getpid());
  for (int s = 0; s < 2; ++s) {
    Meta& m = reports[s].meta;
    m.runs = o.rounds * o.block_runs;
    m.warmup = o.warmup;
    m.deadline_ms = o.deadline_ms;
    m.interleave_id = id;
    m.interleave_side = s == 0 ? "base" : "head";
    m.interleave_order = "ABBA";
    for (const auto& n : names[s]) reports[s].scenes.push_back({n, {}, -1, {}});
  }
  const long total = long(names[0].size()) * (2 * o.warmup + 2 * o.rounds * o.block_runs);
  cli::Progress progress(total);
  long done = 0;
  for (std::size_t sc = 0; sc < names[0].size(); ++sc) {
    const std::string idx = std::to_string(sc) + " ";
    if (o.warmup > 0)
      for (Child* c : sides) {
        c->ask("warmup " + idx + std::to_string(o.warmup));
        progress.update(names[0][sc] + " warm-up", done += o.warmup);
      }
    for (long r = 0; r < o.rounds; ++r)
      for (int k = 0; k < 2; ++k) {
        const int s = (r % 2 == 0) == (k == 0) ? 0 : 1;  // ABBA: base first in even rounds
        const json a = sides[s]->ask("run " + idx + std::to_string(o.block_runs));
        reports[s].scenes[sc].append_block(block_from_json(a, names[s][sc], sides[s]->label()));
        progress.update(names[0][sc], done += o.block_runs);
      }
  }
  progress.done();
  for (auto& r : reports)
    for (auto& s : r.scenes) s.deadline_misses = count_misses(s, o.deadline_ms);
  return {std::move(reports[0]), std::move(reports[1])};
}

}  // namespace dfp::bench
