#include "model/precision.h"

#include "model/graph.h"
#include <dfp/error.h>

namespace dfp {

const char* weight_type_name(WeightType t) {
  return t == WeightType::bf16 ? "bf16" : t == WeightType::f16 ? "fp16" : "fp32";
}
const char* part_name(Part p) { return p == Part::encoder ? "encoder" : "decoder"; }

namespace {

bool parse_type(const std::string& s, WeightType* t) {
  if (s == "fp32") return *t = WeightType::f32, true;
  if (s == "bf16") return *t = WeightType::bf16, true;
  if (s == "fp16") return *t = WeightType::f16, true;
  return false;
}

}  // namespace

Precision parse_precision(const std::string& text) {
  const std::string choices = "expected fp32, bf16, fp16 or per part encoder=fp32|bf16|fp16,decoder=fp32|bf16|fp16";
  Precision p;
  WeightType t;
  if (parse_type(text, &t)) return {t, t};
  bool seen[2] = {false, false};
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const std::size_t comma = std::min(text.find(',', begin), text.size());
    const std::string item = text.substr(begin, comma - begin);
    const std::size_t eq = item.find('=');
    const std::string part = item.substr(0, eq), type = eq == std::string::npos ? "" : item.substr(eq + 1);
    const int i = part == "encoder" ? 0 : part == "decoder" ? 1 : -1;
    if (i < 0 || !parse_type(type, &t))
      throw Error("--precision '" + text + "': cannot read '" + item + "' (" + choices + ")");
    if (seen[i]) throw Error("--precision '" + text + "': part '" + part + "' given twice");
    seen[i] = true;
    (i == 0 ? p.encoder : p.decoder) = t;
    begin = comma + 1;
  }
  return p;
}

std::string precision_name(const Precision& p) {
  if (p.encoder == p.decoder) return weight_type_name(p.encoder);
  return std::string("encoder=") + weight_type_name(p.encoder) + ",decoder=" + weight_type_name(p.decoder);
}

std::vector<GemmWeight> gemm_weights(const Config& c) {
  std::vector<GemmWeight> out;
  for (const BlockDesc& b : build_graph(c)) {
    if (b.role == Role::token_pre_project || b.role == Role::speed_limit_emb) continue;
    const Part part = b.stage == Stage::time_embedding || b.stage == Stage::denoiser ? Part::decoder : Part::encoder;
    for (const OpDesc& op : b.ops) {
      if (op.kind != OpKind::linear && op.kind != OpKind::mlp) continue;
      if (op.param == "tokens_mlp.") continue;
      for (const TensorSpec& t : op.tensors)
        if (t.shape.size() == 2) out.push_back({b.prefix + t.name, part});
    }
  }
  return out;
}

}  // namespace dfp
