// The runtime's way into a dfp::Model (internal, not installed): the
// verified model file and the packed weights behind the opaque public type.
#pragma once

#include <memory>
#include <string>

#include <dfp/planner.h>

namespace dfp {

class ModelFile;
struct BoundWeights;

struct Model::Impl {
  std::shared_ptr<const ModelFile> file;
  std::unique_ptr<const BoundWeights> weights;
  std::string precision;  // precision_name() of the file's
};

struct ModelAccess {
  static const Model::Impl& impl(const Model& m) { return *m.impl_; }
  // Binds the weights of a verified file (Model::load and from_bytes use it).
  static std::shared_ptr<const Model> from_file(std::shared_ptr<const ModelFile> file);
};

inline const ModelFile& model_file(const Model& m) { return *ModelAccess::impl(m).file; }
inline const BoundWeights& model_weights(const Model& m) { return *ModelAccess::impl(m).weights; }
inline std::shared_ptr<const Model> model_from_file(std::shared_ptr<const ModelFile> file) {
  return ModelAccess::from_file(std::move(file));
}

}  // namespace dfp
