#include "tools/dfp-batch/batch_lib.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include <dfp/error.h>
#include "runtime/core/team.h"
#include "tools/common/cli.h"
#include "tools/common/plan_json.h"

namespace dfp::batch {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kWorstCase = "worst-case:";

void add_list(const std::string& path, std::vector<std::string>& out) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot read the scene list");
  for (std::string line; std::getline(f, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto b = line.find_first_not_of(" \t");
    if (b == std::string::npos || line[b] == '#') continue;
    out.push_back(line.substr(b, line.find_last_not_of(" \t") - b + 1));
  }
}

}  // namespace

std::vector<std::string> expand_inputs(const std::vector<std::string>& inputs) {
  std::vector<std::string> out;
  for (const auto& in : inputs) {
    if (in.rfind('@', 0) == 0) {
      add_list(in.substr(1), out);
      continue;
    }
    if (in.rfind(kWorstCase, 0) == 0) {
      out.push_back(in);
      continue;
    }
    std::error_code ec;
    const auto st = fs::status(in, ec);
    if (ec || !fs::exists(st)) throw Error(in + ": no such scene file or directory");
    if (!fs::is_directory(st)) {
      out.push_back(in);
      continue;
    }
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(in, ec))
      if (e.path().extension() == ".npz" && !e.is_directory()) files.push_back(e.path().string());
    if (ec) throw Error(in + ": cannot read the directory (" + ec.message() + ")");
    std::sort(files.begin(), files.end());
    out.insert(out.end(), files.begin(), files.end());
  }
  return out;
}

std::vector<std::string> worst_case_names(long n) {
  std::vector<std::string> v;
  for (long i = 1; i <= n; ++i) v.push_back(kWorstCase + std::to_string(i));
  return v;
}

Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  if (slash == std::string::npos)
    throw std::invalid_argument("option --shard expects i/n (job i of n, 0 <= i < n), got '" + text + "'");
  Shard s;
  s.count = long(cli::parse_integer(text.substr(slash + 1), "option --shard (i/n): n", 1, 1000000000));
  s.index = long(cli::parse_integer(text.substr(0, slash), "option --shard (i/n): i", 0, s.count - 1));
  return s;
}

std::vector<std::size_t> shard_positions(std::size_t n, Shard s) {
  std::vector<std::size_t> v;
  for (std::size_t i = std::size_t(s.index); i < n; i += std::size_t(s.count)) v.push_back(i);
  return v;
}

std::string record_ok(std::size_t index, const std::string& scene, const Config& c, const Planner& planner,
                      const PlanOptions& opt, const Plan& plan, const PhaseTimes& t, double load_ms) {
  nlohmann::ordered_json j = {{"index", index}, {"scene", scene}, {"ok", true}, {"load_ms", std::round(load_ms * 1e6) / 1e6}};
  const nlohmann::json doc = tools::plan_document(c, planner, opt, "generator", plan, t);
  for (const auto& [k, v] : doc.items()) j[k] = v;
  return j.dump();
}

std::string record_error(std::size_t index, const std::string& scene, const std::string& stage,
                         const std::string& error) {
  return nlohmann::ordered_json{{"index", index}, {"scene", scene}, {"ok", false}, {"stage", stage}, {"error", error}}
      .dump();
}

namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// Writes records in the order of their positions as they complete.
class OrderedWriter {
 public:
  OrderedWriter(std::ostream& out, long total, const std::function<void(long, long, double)>& on_record)
      : out_(out), total_(total), on_record_(on_record), start_(Clock::now()) {}
  void put(std::size_t k, std::string line, bool ok) {
    std::lock_guard<std::mutex> lock(m_);
    pending_.emplace(k, std::move(line));
    (ok ? ok_ : failed_)++;
    while (!pending_.empty() && pending_.begin()->first == next_) {
      out_ << pending_.begin()->second << '\n';
      out_.flush();
      if (!out_) throw Error("the records cannot be written (disk full? closed pipe?)");
      pending_.erase(pending_.begin());
      ++next_;
      if (on_record_) on_record_(long(next_), total_, ms_between(start_, Clock::now()) / 1e3);
    }
  }
  long ok() const { return ok_; }
  long failed() const { return failed_; }

 private:
  std::ostream& out_;
  long total_;
  const std::function<void(long, long, double)>& on_record_;
  Clock::time_point start_;
  std::mutex m_;
  std::map<std::size_t, std::string> pending_;
  std::size_t next_ = 0;
  long ok_ = 0, failed_ = 0;
};

}  // namespace

Result run(std::shared_ptr<const Model> model, const std::vector<std::string>& scenes,
           const std::vector<std::size_t>& positions, const Options& o, std::ostream& out,
           const std::function<void(long, long, double)>& on_record) {
  const Config& c = model->config();
  const int jobs = std::max(1, std::min<int>(o.jobs, int(std::max<std::size_t>(1, positions.size()))));
  std::vector<int> cpus = o.cores.empty() ? allowed_cpus() : o.cores;
  OrderedWriter writer(out, long(positions.size()), on_record);
  std::atomic<std::size_t> next{0};
  std::mutex error_m;
  std::exception_ptr fatal;

  auto worker = [&](int j) {
    try {
      PlannerOptions po;
      po.threads = 1;
      po.pin = o.pin && !cpus.empty();
      po.pin_caller = po.pin;  // the job is its own planner's only thread
      if (po.pin) po.cores = {cpus[std::size_t(j) % cpus.size()]};
      Planner planner(model, po);
      PlanOptions opt = o.plan;
      PhaseTimes times;
      opt.profile = &times;
      opt.trace = nullptr;
      Plan plan;
      for (std::size_t k; (k = next.fetch_add(1)) < positions.size();) {
        {
          std::lock_guard<std::mutex> lock(error_m);
          if (fatal) return;
        }
        const std::size_t index = positions[k];
        const std::string& name = scenes[index];
        Scene scene;
        const auto t0 = Clock::now();
        try {
          if (name.rfind(kWorstCase, 0) == 0)
            scene = Scene::worst_case(c, std::uint64_t(cli::parse_integer(name.substr(std::string(kWorstCase).size()),
                                                                           name + ": the seed", 0, cli::kMaxSeed)));
          else
            scene = Scene::from_npz(name, c);
        } catch (const std::exception& e) {
          writer.put(k, record_error(index, name, "load", e.what()), false);
          continue;
        }
        const auto t1 = Clock::now();
        try {
          planner.plan(scene, opt, plan);
        } catch (const std::exception& e) {
          writer.put(k, record_error(index, name, "plan", e.what()), false);
          continue;
        }
        writer.put(k, record_ok(index, name, c, planner, opt, plan, times, ms_between(t0, t1)), true);
      }
    } catch (...) {  // a planner that cannot be made, or output that cannot be written
      std::lock_guard<std::mutex> lock(error_m);
      if (!fatal) fatal = std::current_exception();
    }
  };

  const auto start = Clock::now();
  std::vector<std::thread> threads;
  for (int j = 1; j < jobs; ++j) threads.emplace_back(worker, j);
  worker(0);
  for (auto& t : threads) t.join();
  if (fatal) std::rethrow_exception(fatal);
  Result r;
  r.seconds = ms_between(start, Clock::now()) / 1e3;
  r.ok = writer.ok();
  r.failed = writer.failed();
  return r;
}

}  // namespace dfp::batch
