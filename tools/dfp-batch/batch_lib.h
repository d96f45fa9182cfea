// dfp-batch's library, so the tests call it directly: the list of scenes a
// command line names, the shard of it a job plans, the JSON Lines record
// of each scene, and the workers (J planners of one thread each) that plan
// a shard and write its records in order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <dfp/planner.h>

namespace dfp::batch {

// The scenes `inputs` name, in order: a file as given; a directory: the
// *.npz files in it (not recursive), sorted by name; "@list.txt" or a
// --list file: one path per line (blank lines and lines starting with '#'
// skipped), relative paths relative to the working directory. Throws
// dfp::Error naming an input that does not exist or a list that cannot be
// read.
std::vector<std::string> expand_inputs(const std::vector<std::string>& inputs);
// "worst-case:1" .. "worst-case:n": synthetic scenes (Scene::worst_case
// with that seed), for throughput runs without scene files.
std::vector<std::string> worst_case_names(long n);

// --shard i/n: the job with index i of n plans the scenes whose position in
// the whole list is i modulo n, so n jobs together plan every scene exactly
// once, and the list need not be split by hand.
struct Shard {
  long index = 0, count = 1;
};
// "i/n" with 0 <= i < n; throws std::invalid_argument naming the text.
Shard parse_shard(const std::string& text);
// The positions, ascending, of shard `s` among `n` scenes.
std::vector<std::size_t> shard_positions(std::size_t n, Shard s);

// One JSON Lines record (no newline): {"index": position in the whole
// list, "scene": name, "ok": true, "load_ms" (reading and validating the
// file), then dfp-plan --json's document (tools/common/plan_json.h: the
// trajectory, the sampler settings, timing_ms, ...)}, or {"index", "scene",
// "ok": false, "stage": "load" | "plan", "error": the message}.
std::string record_ok(std::size_t index, const std::string& scene, const Config& c, const Planner& planner,
                      const PlanOptions& opt, const Plan& plan, const PhaseTimes& t, double load_ms);
std::string record_error(std::size_t index, const std::string& scene, const std::string& stage,
                         const std::string& error);

struct Options {
  int jobs = 1;             // planners, one thread each
  bool pin = true;          // job j pinned to cores[j % cores.size()]
  std::vector<int> cores;   // empty: the CPUs this process may use
  PlanOptions plan;         // seed and sampler overrides (profile and trace are the workers')
};

struct Result {
  long ok = 0, failed = 0;
  double seconds = 0;  // wall time of the planning (the model loaded before)
  double plans_per_second() const { return seconds > 0 ? double(ok) / seconds : 0; }
};

// Plans scenes[positions[k]] for every k on `o.jobs` workers and writes one
// record per scene to `out`, in the order of `positions`, each flushed as
// soon as it and every record before it are done; a scene that fails to load
// or plan gets its error record and the others go on. `on_record(done,
// total)` runs after each write (the progress bar). Throws dfp::Error when a
// planner cannot be made or `out` cannot be written.
Result run(std::shared_ptr<const Model> model, const std::vector<std::string>& scenes,
           const std::vector<std::size_t>& positions, const Options& o, std::ostream& out,
           const std::function<void(long, long, double)>& on_record = {});

}  // namespace dfp::batch
