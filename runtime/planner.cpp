#include "runtime/planner.h"

#include "kernels/kernels.h"
#include "model/io/error.h"
#include "runtime/executor.h"
#include "runtime/model_file.h"

namespace dfp {

std::shared_ptr<const Model> Model::load(const std::string& path) { return from_file(ModelFile::open(path)); }

std::shared_ptr<const Model> Model::from_file(std::shared_ptr<const ModelFile> file) {
  std::shared_ptr<Model> m(new Model());
  m->file_ = std::move(file);
  m->weights_ = BoundWeights::bind(*m->file_);
  return m;
}

Model::~Model() = default;

const Config& Model::config() const { return file_->config(); }

namespace {

// The CPU of each team member: -1 for one the planner leaves alone, empty
// when it pins none.
std::vector<int> member_cores(const PlannerOptions& o) {
  if (!o.pin) return {};
  std::vector<int> cores = o.cores;
  if (!cores.empty() && int(cores.size()) != o.threads)
    throw Error("Planner: " + std::to_string(cores.size()) + " cores given for threads = " +
                std::to_string(o.threads) + ", expected one per thread (or none)");
  for (std::size_t i = 0; i < cores.size(); ++i)
    if (cores[i] < 0 || cores[i] >= CPU_SETSIZE)
      throw Error("Planner: cores[" + std::to_string(i) + "] = " + std::to_string(cores[i]) +
                  ", expected a CPU number 0 .. " + std::to_string(CPU_SETSIZE - 1));
  if (cores.empty()) {
    const std::vector<int> allowed = allowed_cpus();
    if (int(allowed.size()) < o.threads) return {};
    cores.assign(allowed.begin(), allowed.begin() + o.threads);
  }
  if (!o.pin_caller) cores[0] = -1;
  for (int c : cores)
    if (c >= 0) return cores;
  return {};
}

}  // namespace

Planner::Planner(std::shared_ptr<const Model> model, PlannerOptions options) : model_(std::move(model)) {
  if (!model_) throw Error("Planner: no model");
  if (options.threads < 1 || options.threads > 64)
    throw Error("Planner: threads = " + std::to_string(options.threads) + ", expected 1 .. 64");
  if (options.spin_us < 0 || options.spin_us > 1000000)
    throw Error("Planner: spin_us = " + std::to_string(options.spin_us) + ", expected 0 .. 1000000");
  // The kernels' ISA path is chosen here, on the constructing thread, not at
  // the first kernel call inside a team job: a DFP_ISA the CPU cannot run is
  // this constructor's error.
  try {
    (void)kernels::active_isa();
  } catch (const std::exception& e) {
    throw Error(std::string("Planner: ") + e.what());
  }
  session_ = std::make_unique<Session>(model_, options, member_cores(options));
}

const std::vector<int>& Planner::cores() const { return session_->cores(); }

const char* Planner::kernel_path() const { return session_->kernel_path(); }

const char* Planner::isa() const { return kernels::isa_name(kernels::active_isa()); }

std::uint64_t Planner::slices_run(int member) const { return session_->team().slices_run(member); }

Planner::~Planner() = default;

int Planner::threads() const { return session_->threads(); }

Plan Planner::plan(const Scene& scene, const PlanOptions& options) {
  Plan p;
  plan(scene, options, p);
  return p;
}

void Planner::plan(const Scene& scene, const PlanOptions& options, Plan& out) { session_->plan(scene, options, out); }

void Planner::encode(const Scene& scene, const PlanOptions& options) { session_->encode(scene, options); }

void Planner::denoise(const PlanOptions& options, Plan& out) { session_->denoise(options, out); }

}  // namespace dfp
