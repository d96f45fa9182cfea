#include <dfp/planner.h>

#include <cctype>
#include <cstdio>
#include <mutex>

#include "kernels/kernels.h"
#include "model/format.h"
#include <dfp/error.h>
#include "runtime/core/session.h"
#include "runtime/core/log.h"
#include "runtime/core/model_access.h"
#include "model/model_file.h"

namespace dfp {

namespace {

// What a file that failed to load as a model file is, from its first bytes,
// when it is one of the files a user holds before dfp-export: the advice to
// append to the loader's error, or "".
std::string not_a_model_hint(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return "";
  unsigned char b[16] = {};
  const std::size_t n = std::fread(b, 1, sizeof b, f);
  std::fclose(f);
  std::uint64_t header = 0;  // safetensors: little-endian JSON header length, then '{'
  for (int i = 7; i >= 0; --i) header = header << 8 | b[i];
  std::size_t first = 0;
  while (first < n && std::isspace(b[first])) ++first;
  std::string what;
  if (n >= 4 && b[0] == 'P' && b[1] == 'K' && b[2] == 3 && b[3] == 4)
    what = "a zip archive (a PyTorch .pth checkpoint, or a NumPy .npz scene)";
  else if (n >= 9 && b[8] == '{' && header > 1)
    what = "a safetensors checkpoint";
  else if (first < n && b[first] == '{')
    what = "a JSON file (DP's args.json?)";
  else if (n >= 2 && b[0] == 0x80 && b[1] <= 5)
    what = "a pickle (a legacy PyTorch checkpoint; re-save it with torch.save)";
  if (what.empty()) return "";
  return "; it looks like " + what +
         ": convert a checkpoint with `dfp-export --args args.json --weights model.pth|model.safetensors -o "
         "model.dfp` and load model.dfp";
}

}  // namespace

std::shared_ptr<const Model> Model::load(const std::string& path) {
  std::shared_ptr<const ModelFile> file;
  try {
    file = ModelFile::open(path);
  } catch (const Error& e) {
    const std::string hint = not_a_model_hint(path);
    if (hint.empty()) throw;
    throw Error(e.what() + hint);
  }
  return ModelAccess::from_file(std::move(file));
}

std::shared_ptr<const Model> Model::from_bytes(const void* data, std::size_t size, const std::string& name) {
  if (!data && size > 0) throw Error(name + ": no data for " + std::to_string(size) + " bytes");
  return ModelAccess::from_file(ModelFile::from_bytes(static_cast<const std::uint8_t*>(data), size, name));
}

std::shared_ptr<const Model> ModelAccess::from_file(std::shared_ptr<const ModelFile> file) {
  auto impl = std::make_unique<Model::Impl>();
  impl->weights = BoundWeights::bind(*file);
  impl->precision = precision_name(file->precision());
  impl->file = std::move(file);
  return std::shared_ptr<const Model>(new Model(std::move(impl)));
}

Model::Model(std::unique_ptr<const Impl> impl) : impl_(std::move(impl)) {}

Model::~Model() = default;

const Config& Model::config() const { return impl_->file->config(); }

std::uint32_t Model::schema_version() const { return impl_->file->schema_version(); }

const std::string& Model::producer() const { return impl_->file->producer(); }

const std::string& Model::precision() const { return impl_->precision; }

const char* Model::bf16_path() const {
  return impl_->weights->precision.any_bf16() ? kernels::bf16_path_name(impl_->weights->bf16_path) : "none";
}

const char* Model::fp16_path() const {
  return impl_->weights->precision.any_f16() ? kernels::f16_path_name(impl_->weights->f16_path) : "none";
}

namespace {

std::mutex g_log_mu;
LogHandler g_log = nullptr;
void* g_log_user = nullptr;

}  // namespace

void set_log_handler(LogHandler handler, void* user) {
  std::lock_guard<std::mutex> lock(g_log_mu);
  g_log = handler;
  g_log_user = user;
}

void log_message(LogLevel level, const std::string& message) {
  LogHandler handler;
  void* user;
  {
    std::lock_guard<std::mutex> lock(g_log_mu);
    handler = g_log, user = g_log_user;
  }
  if (handler) handler(level, message.c_str(), user);  // outside the lock: it may set another handler
}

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
  if (options.max_candidates < 1 || options.max_candidates > kMaxCandidates)
    throw Error("Planner: max_candidates = " + std::to_string(options.max_candidates) + ", expected 1 .. " +
                std::to_string(kMaxCandidates));
  // The kernels' ISA path is chosen here, on the constructing thread, not at
  // the first kernel call inside a team job: a DFP_ISA the CPU cannot run is
  // this constructor's error.
  try {
    (void)kernels::active_isa();
  } catch (const std::exception& e) {
    throw Error(std::string("Planner: ") + e.what());
  }
  session_ = Session::create(model_, options, member_cores(options));
}

const std::vector<int>& Planner::cores() const { return session_->cores(); }

const char* Planner::kernel_path() const { return session_->kernel_path(); }

const char* Planner::isa() const { return kernels::isa_name(kernels::active_isa()); }

std::uint64_t Planner::slices_run(int member) const { return session_->team().slices_run(member); }

Planner::~Planner() = default;

int Planner::threads() const { return session_->threads(); }

int Planner::max_steps() const { return session_->max_steps(); }

int Planner::max_candidates() const { return session_->max_candidates(); }

const char* library_version() { return DFP_VERSION; }

std::uint32_t supported_schema_version() { return kSchemaVersion; }

Plan Planner::plan(const Scene& scene, const PlanOptions& options) {
  Plan p;
  plan(scene, options, p);
  return p;
}

void Planner::plan(const Scene& scene, const PlanOptions& options, Plan& out) { session_->plan(scene, options, out); }

void Planner::encode(const Scene& scene, const PlanOptions& options) { session_->encode(scene, options); }

void Planner::denoise(const PlanOptions& options, Plan& out) { session_->denoise(options, out); }
void Planner::set_guidance(const std::vector<Guidance*>& guidance) { session_->set_guidance(guidance); }
void Planner::plan_candidates(const Scene& scene, int K, const PlanOptions& options, Candidates& out,
                              const CandidateOptions& candidates) {
  session_->plan_candidates(scene, K, options, candidates, out);
}

}  // namespace dfp
