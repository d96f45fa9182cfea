// The graph as the description of the network's tensors: each op names the
// weights it reads, expected_tensors() is a walk over them, and that walk is
// what the golden checkpoints hold and what a model file lays out.
#include <doctest/doctest.h>

#include <map>
#include <set>

#include "model/config.h"
#include "model/export.h"
#include "model/format.h"
#include "model/fp_config.h"
#include "model/graph.h"
#include "model/model_file.h"
#include "tests/common/cases.h"

using namespace dfp;

namespace {

// Every tensor an op of the graph reads, by full name (each exactly once).
std::map<std::string, std::vector<std::int64_t>> op_tensors(const std::vector<BlockDesc>& g) {
  std::map<std::string, std::vector<std::int64_t>> m;
  for (const BlockDesc& b : g)
    for (const OpDesc& op : b.ops)
      for (const TensorSpec& t : op.tensors) CHECK_MESSAGE(m.emplace(b.prefix + t.name, t.shape).second, t.name);
  return m;
}

Config golden_config(const std::string& name) {
  return name == "fp_small" ? read_fp_config(test::data("fp_small/config.yaml"))
                            : read_args_json(test::data(name + "/args.json"));
}

}  // namespace

TEST_CASE("the walk over the graph's op tensors gives every golden checkpoint's names and shapes") {
  for (const char* name : {"dfp_small", "dp_small", "fp_small"}) {
    CAPTURE(name);
    const Config c = golden_config(name);
    const io::TensorMap sd = read_checkpoint(test::data(std::string(name) + "/model.safetensors"), c);
    const auto walk = expected_tensors(c);
    CHECK(walk.size() == sd.size());
    std::set<std::string> seen;
    for (const TensorSpec& t : walk) {
      CHECK_MESSAGE(seen.insert(t.name).second, t.name);
      auto it = sd.find(t.name);
      REQUIRE_MESSAGE(it != sd.end(), t.name);
      CHECK_MESSAGE(it->second.shape == t.shape, t.name);
    }
    // The walk adds nothing and drops nothing: it is the ops' tensors, reordered.
    const auto ops = op_tensors(build_graph(c));
    CHECK(ops.size() == walk.size());
    for (const TensorSpec& t : walk) CHECK_MESSAGE(ops.count(t.name) == 1, t.name);
  }
}

TEST_CASE("the walk lists a block's tensors in registration order, not in the order its ops compute") {
  // A DiT block computes adaLN_modulation first; DiTBlock.__init__ registers it last.
  Config c = default_config(Arch::dfp);
  set_default_normalizers(c);
  const auto g = build_graph(c);
  const BlockDesc* dit = nullptr;
  for (const BlockDesc& b : g)
    if (b.role == Role::dit_block && b.index == 0) dit = &b;
  REQUIRE(dit);
  CHECK(dit->ops[1].tensors.front().name == "adaLN_modulation.1.weight");
  const auto walk = expected_tensors(c);
  std::size_t first = walk.size(), last = 0;
  for (std::size_t i = 0; i < walk.size(); ++i)
    if (walk[i].name.rfind(dit->prefix, 0) == 0) first = std::min(first, i), last = i;
  CHECK(walk[first].name == dit->prefix + "norm1.weight");
  CHECK(walk[last].name == dit->prefix + "adaLN_modulation.1.bias");
}

TEST_CASE("a model file lays out and loads the tensors the graph's ops read, in the walk's order") {
  for (Arch a : {Arch::dfp, Arch::dp, Arch::fp}) {
    CAPTURE(arch_name(a));
    Config c = default_config(a);
    c.hidden_dim = 64, c.num_heads = 4, c.decoder_depth = 1, c.encoder_depth = 1;
    c.agent_mixer_depth = c.lane_mixer_depth = 1, c.encoder_dim = 48;
    set_default_normalizers(c);
    c.validate();
    const auto bytes = build_model_file(c, random_weights(c, 1), "test");
    const auto f = ModelFile::from_bytes(bytes.data(), bytes.size(), "m.dfp");
    const auto walk = expected_tensors(c);
    REQUIRE(f->tensors().size() == walk.size());
    for (std::size_t i = 0; i < walk.size(); ++i) CHECK(f->tensors()[i].name == walk[i].name);
    // The graph the loader checked carries the op tensors, and each is the file's tensor of that shape.
    std::size_t n = 0;
    for (const BlockDesc& b : f->graph())
      for (const OpDesc& op : b.ops)
        for (const TensorSpec& t : op.tensors) {
          const std::string name = b.prefix + t.name;
          CHECK_MESSAGE(f->tensor_info(name).shape == t.shape, name);
          ++n;
        }
    CHECK(n == walk.size());
  }
}
