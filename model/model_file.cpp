#include "model/model_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>

#include "model/format.h"
#include <dfp/error.h>
#include "kernels/bf16.h"
#include "kernels/f16.h"
#include "model/io/tensor.h"
#include "model/values.h"
#include "model/weights_hash.h"
#include "schema/dfp_model_generated.h"

namespace dfp {

namespace {

const char* dtype_str(fb::DType t) {
  switch (t) {
    case fb::DType::F32: return "f32";
    case fb::DType::F16: return "f16";
    case fb::DType::BF16: return "bf16";
  }
  return "unknown";
}

// The linear weights' types as the loader numbers them (part_type below).
constexpr const char* kTypeNames[3] = {"f32", "bf16", "f16"};
constexpr WeightType kTypes[3] = {WeightType::f32, WeightType::bf16, WeightType::f16};

std::string hex64(std::uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%016llx", static_cast<unsigned long long>(v));
  return b;
}

std::vector<float> floats(const flatbuffers::Vector<float>* v) {
  return v ? std::vector<float>(v->begin(), v->end()) : std::vector<float>{};
}

}  // namespace

std::shared_ptr<const ModelFile> ModelFile::open(const std::string& path) {
  std::shared_ptr<ModelFile> m(new ModelFile());
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error(path + ": cannot open: " + std::strerror(errno));
  struct stat st;
  if (fstat(fd, &st) != 0) {
    ::close(fd);
    throw Error(path + ": cannot stat: " + std::strerror(errno));
  }
  m->size_ = std::size_t(st.st_size);
  if (m->size_ > 0) {
    void* p = mmap(nullptr, m->size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      ::close(fd);
      throw Error(path + ": cannot map: " + std::strerror(errno));
    }
    m->mapping_ = p;
    m->base_ = static_cast<const std::uint8_t*>(p);
  }
  ::close(fd);
  m->load(path);
  return m;
}

std::shared_ptr<const ModelFile> ModelFile::from_bytes(const std::uint8_t* data, std::size_t size,
                                                       const std::string& name) {
  std::shared_ptr<ModelFile> m(new ModelFile());
  m->size_ = size;
  m->owned_ = static_cast<std::uint8_t*>(std::aligned_alloc(64, (size + 63) / 64 * 64 + 64));
  if (!m->owned_) throw Error(name + ": out of memory for " + std::to_string(size) + " bytes");
  if (size) std::memcpy(m->owned_, data, size);
  m->base_ = m->owned_;
  m->load(name);
  return m;
}

ModelFile::~ModelFile() {
  if (mapping_) munmap(mapping_, size_);
  std::free(owned_);
}

const TensorInfo& ModelFile::tensor_info(const std::string& name) const {
  // tensors_ is in expected_tensors() order; a map would be faster but this
  // runs only while binding weights at load.
  for (const auto& t : tensors_)
    if (t.name == name) return t;
  throw Error(name_ + ": no tensor '" + name + "'");
}

const float* ModelFile::tensor(const std::string& name) const {
  const TensorInfo& t = tensor_info(name);
  if (!t.data) throw Error(name_ + ": tensor '" + name + "' is " + t.dtype + ", expected f32 here");
  return t.data;
}

void ModelFile::load(const std::string& name) {
  name_ = name;
  const std::string& f = name_;
  if (size_ < 8)
    throw Error(f + ": truncated: " + std::to_string(size_) + " bytes, expected at least 8 (a FlatBuffers header)");
  if (!flatbuffers::BufferHasIdentifier(base_, fb::ModelIdentifier())) {
    std::string id(reinterpret_cast<const char*>(base_ + 4), 4);
    for (auto& ch : id)
      if (ch < 32 || ch > 126) ch = '?';
    throw Error(f + ": wrong file identifier '" + id + "', expected '" + kFileIdentifier + "' (not a dfp model file)");
  }
  if (reinterpret_cast<std::uintptr_t>(base_) % 64 != 0)
    throw Error(f + ": buffer is not 64-byte aligned");
  flatbuffers::Verifier::Options opts;
  opts.max_tables = 10'000'000;
  if (size_ >= FLATBUFFERS_MAX_BUFFER_SIZE)
    throw Error(f + ": " + std::to_string(size_) + " bytes, expected less than " +
                std::to_string(FLATBUFFERS_MAX_BUFFER_SIZE) + " (the FlatBuffers limit)");
  flatbuffers::Verifier v(base_, size_, opts);
  if (!fb::VerifyModelBuffer(v))
    throw Error(f + ": corrupt or truncated model file (" + std::to_string(size_) +
                " bytes): FlatBuffers verification failed");
  const fb::Model* m = fb::GetModel(base_);
  schema_version_ = m->schema_version();
  if (schema_version_ == 0) throw Error(f + ": schema_version is missing (expected 1 .. " + std::to_string(kSchemaVersion) + ")");
  if (schema_version_ > kSchemaVersion)
    throw Error(f + ": schema version " + std::to_string(schema_version_) + " is newer than this runtime reads (" +
                std::to_string(kSchemaVersion) + "); upgrade the runtime or re-export with this dfp-export");
  producer_ = m->producer() ? m->producer()->str() : "";

  // Sizes and statistics.
  const fb::Sizes* s = m->sizes();
  if (!s) throw Error(f + ": missing table 'sizes'");
  Config& c = config_;
  switch (m->architecture()) {
    case fb::Architecture::DFP: c.arch = Arch::dfp; break;
    case fb::Architecture::DP: c.arch = Arch::dp; break;
    case fb::Architecture::FP: c.arch = Arch::fp; break;
    default:
      throw Error(f + ": unknown architecture " + std::to_string(int(m->architecture())) +
                  " (expected 0 = DFP, 1 = DP or 2 = FP)");
  }
  // Every size (include/dfp/sizes.inc); validate() below bounds them before
  // anything is computed from them.
#define DFP_SIZE(name, ...) c.name = s->name();
#include <dfp/sizes.inc>
  if (m->state_normalizer())
    for (const auto* n : *m->state_normalizer()) c.state_normalizer.push_back({floats(n->mean()), floats(n->std())});
  if (m->observation_normalizer())
    for (const auto* n : *m->observation_normalizer()) {
      const std::string key = n->key() ? n->key()->str() : "";
      bool known = false;
      for (const auto& k : observation_keys(c.arch))
        if (key == k.key) {
          known = true;
          if (n->mean() == nullptr || n->std() == nullptr || int(n->mean()->size()) != k.features ||
              int(n->std()->size()) != k.features)
            throw Error(f + ": observation normaliser '" + key + "' needs " + std::to_string(k.features) +
                        " mean and std values");
        }
      if (!known) throw Error(f + ": unknown observation normaliser key '" + key + "'");
      c.observation_normalizer[key] = {floats(n->mean()), floats(n->std())};
    }
  if (const auto* sd = m->sampler()) {
    c.sampler.steps = sd->steps();
    c.sampler.cfg_weight = sd->cfg_weight();
    c.sampler.history_anneal_beta = sd->history_anneal_beta();
    c.sampler.init_noise_std = sd->init_noise_std();
    c.sampler.t_0 = sd->t_0();
    c.sampler.t_max = sd->t_max();
    if (sd->ode_method() > 1 || sd->assembly() > 1 || sd->cfg_drop() > 1)
      throw Error(f + ": sampler ode_method = " + std::to_string(sd->ode_method()) + ", assembly = " +
                  std::to_string(sd->assembly()) + ", cfg_drop = " + std::to_string(sd->cfg_drop()) +
                  ": expected 0 or 1 each");
    c.sampler.ode_method = OdeMethod(sd->ode_method());
    c.sampler.assembly = Assembly(sd->assembly());
    c.sampler.cfg_drop = CfgDrop(sd->cfg_drop());
    c.sampler.cfg_neighbor_num = sd->cfg_neighbor_num();
    c.sampler.obs_normalized = sd->obs_normalized();
  }
  try {
    c.validate();
  } catch (const Error& e) {
    throw Error(f + ": " + e.what());
  }

  // Tensors: exactly the expected set, each with its exact shape and dtype.
  const auto* tv = m->tensors();
  std::map<std::string, const fb::Tensor*> present;
  if (tv)
    for (const auto* t : *tv) {
      if (!t->name()) throw Error(f + ": a tensor has no name");
      if (!present.emplace(t->name()->str(), t).second)
        throw Error(f + ": tensor '" + t->name()->str() + "' appears twice");
    }
  const auto specs = expected_tensors(c);
  // The tensors that may be bf16 (model/precision.h), with their part; the
  // type each part's were found in (-1: none seen yet).
  std::map<std::string, Part> reducible;
  for (const GemmWeight& g : gemm_weights(c)) reducible.emplace(g.name, g.part);
  int part_type[2] = {-1, -1};
  std::string part_first[2];
  for (const auto& spec : specs) {
    auto it = present.find(spec.name);
    if (it == present.end())
      throw Error(f + ": missing tensor '" + spec.name + "' (expected shape " + io::shape_str(spec.shape) + ", f32)");
    const fb::Tensor* t = it->second;
    std::vector<std::int64_t> shape;
    if (t->shape()) {
      // The verifier checks a vector's 4-byte length field, not that 8-byte
      // elements are 8-byte aligned (reading them otherwise is undefined);
      // the writer always aligns them.
      if (reinterpret_cast<std::uintptr_t>(t->shape()->Data()) % alignof(std::int64_t) != 0)
        throw Error(f + ": tensor '" + spec.name + "' has a misaligned shape vector (corrupt model file)");
      shape.assign(t->shape()->begin(), t->shape()->end());
    }
    if (shape != spec.shape)
      throw Error(f + ": tensor '" + spec.name + "' has shape " + io::shape_str(shape) + ", expected " +
                  io::shape_str(spec.shape));
    const auto red = reducible.find(spec.name);
    const bool bf16 = t->dtype() == fb::DType::BF16, f16 = t->dtype() == fb::DType::F16, half = bf16 || f16;
    const char* type_name = bf16 ? "bf16" : f16 ? "f16" : "f32";
    if (t->dtype() != fb::DType::F32 && !(half && red != reducible.end()))
      throw Error(f + ": tensor '" + spec.name + "' has dtype " + dtype_str(t->dtype()) + ", expected f32" +
                  (red != reducible.end() ? " or bf16 or f16 (a linear layer's weight)"
                                          : " (only the linear layers' weights may be bf16 or f16)"));
    const std::uint32_t need = bf16 ? kSchemaVersionBf16 : kSchemaVersionF16;
    if (half && schema_version_ < need)
      throw Error(f + ": tensor '" + spec.name + "' is " + type_name + " in a schema version " +
                  std::to_string(schema_version_) + " file (" + type_name + " tensors need version " +
                  std::to_string(need) + ")");
    if (red != reducible.end()) {
      const int p = int(red->second), type = bf16 ? 1 : f16 ? 2 : 0;
      if (part_type[p] >= 0 && part_type[p] != type)
        throw Error(f + ": tensor '" + spec.name + "' is " + type_name + " but '" + part_first[p] +
                    "' of the same part (" + part_name(red->second) + ") is " + kTypeNames[part_type[p]] +
                    ": expected one type for every linear weight of a part");
      if (part_type[p] < 0) part_type[p] = type, part_first[p] = spec.name;
    }
    const std::uint64_t want = io::checked_bytes(shape, half ? 2 : 4, f + ": tensor '" + spec.name + "'");
    const std::uint64_t got = t->data() ? t->data()->size() : 0;
    if (got != want)
      throw Error(f + ": tensor '" + spec.name + "' holds " + std::to_string(got) + " bytes, expected " +
                  std::to_string(want) + " (shape " + io::shape_str(shape) + (half ? " x 2 bytes)" : " x 4 bytes)"));
    const std::uint8_t* data = t->data() ? t->data()->data() : nullptr;
    if (data && (data < base_ || data + got > base_ + size_))
      throw Error(f + ": tensor '" + spec.name + "' data lies outside the file");
    const std::size_t offset = std::size_t(data - base_);
    if (offset % 64 != 0)
      throw Error(f + ": tensor '" + spec.name + "' data at offset " + std::to_string(offset) +
                  " is not 64-byte aligned");
    const auto* values16 = reinterpret_cast<const std::uint16_t*>(data);
    if (bf16)
      tensors_.push_back({spec.name, shape, "bf16", nullptr, std::size_t(got), values16});
    else if (f16)
      tensors_.push_back({spec.name, shape, "f16", nullptr, std::size_t(got), nullptr, values16});
    else
      tensors_.push_back({spec.name, shape, "f32", reinterpret_cast<const float*>(data), std::size_t(got)});
    present.erase(it);
  }
  if (!present.empty())
    throw Error(f + ": unexpected tensor '" + present.begin()->first + "' (not part of a " + arch_name(c.arch) +
                " model of these sizes)");

  // The weights: the bytes the writer hashed (a flipped byte anywhere in
  // them is caught here), then every value finite and in range (a file
  // edited and re-hashed, or written by another tool).
  const flatbuffers::Optional<std::uint64_t> recorded = m->weights_xxh3();
  if (!recorded.has_value())
    throw Error(f + ": no weights checksum (weights_xxh3): written by a dfp-export that did not checksum its "
                    "weights; export it again");
  WeightsHash hash;
  for (const TensorInfo& t : tensors_) hash.add(t.raw(), t.bytes);
  precision_.encoder = kTypes[std::max(part_type[0], 0)];
  precision_.decoder = kTypes[std::max(part_type[1], 0)];
  weights_xxh3_ = hash.digest();
  if (weights_xxh3_ != *recorded)
    throw Error(f + ": weights checksum mismatch: the file records " + hex64(*recorded) +
                ", its weights hash to " + hex64(weights_xxh3_) + " (corrupt weights; export the model again)");
  for (const TensorInfo& t : tensors_) {
    const std::string what = f + ": tensor '" + t.name + "'";
    if (t.data) {
      check_values(t.data, t.bytes / 4, kMaxAbsWeight, what.c_str());
      continue;
    }
    // bf16 / f16: each value widened (exact), within kMaxAbsWeight rounded
    // to the type (65504 is an fp16 value).
    const bool bf16 = t.bf16 != nullptr;
    const std::uint16_t* v16 = bf16 ? t.bf16 : t.f16;
    const float max_abs = bf16 ? kernels::bf16_round(kMaxAbsWeight) : kMaxAbsWeight;
    for (std::size_t i = 0; i < t.bytes / 2; ++i) {
      const float v = bf16 ? kernels::bf16_to_float(v16[i]) : kernels::f16_to_float(v16[i]);
      if (!(v >= -max_abs && v <= max_abs))
        check_values(&v, 1, max_abs, (what + " (" + t.dtype + ", flat index " + std::to_string(i) + ")").c_str());
    }
  }

  // The graph must be the one this code builds for these sizes.
  const auto want = build_graph(c);
  const auto* g = m->graph() ? m->graph()->blocks() : nullptr;
  const std::size_t nblocks = g ? g->size() : 0;
  if (nblocks != want.size())
    throw Error(f + ": graph has " + std::to_string(nblocks) + " blocks, expected " + std::to_string(want.size()) +
                " for a " + arch_name(c.arch) + " model of these sizes");
  for (std::size_t i = 0; i < nblocks; ++i) {
    const fb::Block* b = g->Get(flatbuffers::uoffset_t(i));
    BlockDesc d;
    d.name = b->name() ? b->name()->str() : "";
    d.stage = Stage(int(b->stage()));
    d.kind = BlockKind(int(b->kind()));
    d.prefix = b->prefix() ? b->prefix()->str() : "";
    d.role = want[i].role, d.index = want[i].index;  // not stored: what the block is follows from the rest
    d.tokens = b->tokens(), d.width = b->width(), d.hidden = b->hidden(), d.out = b->out(), d.heads = b->heads();
    d.activation = Activation(int(b->activation()));
    if (b->ops())
      for (const auto* op : *b->ops())
        d.ops.push_back({OpKind(int(op->kind())), op->param() ? op->param()->str() : "",
                         op->dims() ? std::vector<int>(op->dims()->begin(), op->dims()->end()) : std::vector<int>{}});
    // Nor are the tensors each op reads: they follow from the sizes.
    if (d.ops.size() == want[i].ops.size())
      for (std::size_t j = 0; j < d.ops.size(); ++j) d.ops[j].tensors = want[i].ops[j].tensors;
    if (!(d == want[i]))
      throw Error(f + ": graph block " + std::to_string(i) + " is '" + d.name + "', expected '" + want[i].name +
                  "' (" + block_kind_name(want[i].kind) + " at " + want[i].prefix + ")");
  }
  graph_ = want;
}

}  // namespace dfp
