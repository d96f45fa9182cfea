#include "runtime/planner.h"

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

Planner::Planner(std::shared_ptr<const Model> model, PlannerOptions options) : model_(std::move(model)) {
  if (!model_) throw Error("Planner: no model");
  if (options.threads < 1 || options.threads > 64)
    throw Error("Planner: threads = " + std::to_string(options.threads) + ", expected 1 .. 64");
  std::vector<int> cores = options.cores;
  if (options.pin && cores.empty()) {
    const std::vector<int> allowed = allowed_cpus();
    if (int(allowed.size()) >= options.threads) cores.assign(allowed.begin(), allowed.begin() + options.threads);
  }
  if (!options.pin) cores.clear();
  session_ = std::make_unique<Session>(model_, options, cores);
}

const std::vector<int>& Planner::cores() const { return session_->cores(); }

const char* Planner::kernel_path() const { return session_->kernel_path(); }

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
