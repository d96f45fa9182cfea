// Flow Planner's model side (FLOW_PLANNER.md sections 1, 2, 8): its tensors
// in the official state_dict() order, the export of the golden case's
// official-layout checkpoint (torch.save with ema_state_dict and model, keys
// 'module.'; and .safetensors) with its .hydra/config.yaml, and the config
// reader's interpolation rules and rejections, message for message.
#include <doctest/doctest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "model/config.h"
#include "model/export.h"
#include "model/format.h"
#include "model/fp_config.h"
#include "model/graph.h"
#include <dfp/error.h>
#include "model/io/readers.h"
#include "model/model_file.h"

using namespace dfp;

namespace {

std::string data(const std::string& rel) { return std::string(DFP_TEST_DATA) + "/" + rel; }

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string error_of(const std::string& yaml) {
  try {
    parse_fp_config(yaml, "config.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

// The golden case's config with `from` replaced by `to` (once, and it must be there).
std::string patched(const std::string& from, const std::string& to) {
  std::string y = slurp(data("fp_small/config.yaml"));
  const auto at = y.find(from);
  REQUIRE_MESSAGE(at != std::string::npos, from);
  return y.replace(at, from.size(), to);
}

}  // namespace

TEST_CASE("fp: the tensors of the default size are the official state dict's, in its order (338, 14,276,176 values)") {
  Config c = default_config(Arch::fp);
  set_default_normalizers(c);
  c.validate();
  std::istringstream txt(slurp(data("fp_small/default_tensors.txt")));
  std::vector<std::pair<std::string, std::string>> want;
  for (std::string line; std::getline(txt, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto tab = line.find('\t');
    want.emplace_back(line.substr(0, tab), line.substr(tab + 1));
  }
  const auto got = expected_tensors(c);
  REQUIRE(got.size() == 338);
  REQUIRE(want.size() == got.size());
  std::size_t values = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    CHECK(got[i].name == want[i].first);
    CHECK(io::shape_str(got[i].shape) == want[i].second);
    std::size_t n = 1;
    for (auto d : got[i].shape) n *= std::size_t(d);
    values += n;
  }
  CHECK(values == 14276176);
  CHECK(c.fp_chunks() == 7);
  CHECK(c.fp_tokens() == 114);
}

TEST_CASE("fp: the golden case's config.yaml gives its sizes, normalisers and sampler") {
  const Config c = read_fp_config(data("fp_small/config.yaml"));
  CHECK(c.arch == Arch::fp);
  CHECK(c.hidden_dim == 80);
  CHECK(c.encoder_dim == 48);
  CHECK(c.decoder_depth == 2);
  CHECK(c.num_heads == 4);
  CHECK(c.agent_num == 16);
  CHECK(c.static_objects_num == 5);
  CHECK(c.lane_num == 40);
  CHECK(c.route_num == 10);
  CHECK(c.route_len == 20);
  CHECK(c.time_len == 21);
  CHECK(c.lane_len == 20);
  CHECK(c.action_len == 16);
  CHECK(c.action_overlap == 8);
  CHECK(c.fp_chunks() == 9);
  CHECK(c.fp_tokens() == 70);
  CHECK(c.agent_mixer_depth == 2);
  CHECK(c.agent_mixer_tokens == 32);
  CHECK(c.agent_mixer_channels == 64);
  CHECK(c.route_mixer_tokens == 16);
  CHECK(c.route_mixer_channels == 32);
  CHECK(c.sampler.steps == 4);
  CHECK(c.sampler.ode_method == OdeMethod::midpoint);
  CHECK(c.sampler.cfg_weight == 1.5f);  // flow_ode.cfg_weight: ${..cfg_weight} = model.cfg_weight
  CHECK(c.sampler.init_noise_std == 1.0f);
  CHECK(c.sampler.cfg_neighbor_num == 6);
  CHECK(c.sampler.cfg_drop == CfgDrop::neighbors);
  CHECK(c.sampler.assembly == Assembly::average);
  CHECK(c.sampler.obs_normalized);
  REQUIRE(c.state_normalizer.size() == 1);
  CHECK(c.state_normalizer[0].mean == std::vector<float>{10, 0, 0, 0});
  CHECK(c.state_normalizer[0].std == std::vector<float>{20, 20, 1, 1});
  CHECK(c.observation_normalizer.size() == 5);
  CHECK(c.observation_normalizer.at("lanes_speed_limit").std == std::vector<float>{20});
  CHECK(c.observation_normalizer.at("neighbor_agents_past").std.size() == 11);
  CHECK(!c.observation_normalizer.count("ego_current_state"));
  CHECK(c.signature() == "fp-D80-H4-L2-A16x21-S5-M40x20-R10x20-F80-e48-ma2x32x64-ml2x32x64-mr16x32-a16-o8");
  FpConfigOptions raw;
  raw.obs_normalized = false;
  CHECK(!read_fp_config(data("fp_small/config.yaml"), raw).sampler.obs_normalized);
}

TEST_CASE("fp: the official-layout checkpoint (.pth: ema_state_dict, 'module.' keys) and .safetensors export alike") {
  const Config c = read_fp_config(data("fp_small/config.yaml"));
  std::vector<std::vector<std::uint8_t>> files;
  for (const char* w : {"model.pth", "model.safetensors"}) {
    CAPTURE(w);
    const io::TensorMap sd = read_checkpoint(data(std::string("fp_small/") + w), c);
    std::vector<std::string> ignored;
    const Weights weights = weights_from_state_dict(c, sd, w, &ignored);
    CHECK(ignored.empty());
    CHECK(weights.size() == 238);
    std::size_t values = 0;
    for (auto& [name, t] : weights) values += t.data.size();
    CHECK(values == 847456);
    files.push_back(build_model_file(c, weights, "test"));
    auto m = ModelFile::from_bytes(files.back().data(), files.back().size(), "fp_small.dfp");
    CHECK(m->config().arch == Arch::fp);
    CHECK(m->config().signature() == c.signature());
    CHECK(m->config().sampler.cfg_neighbor_num == 6);
    CHECK(m->graph() == build_graph(c));
    // The action_pe buffer is loaded (FLOW_PLANNER.md 4.2's sinusoid).
    const float* pe = m->tensor("model_decoder.action_pe");
    CHECK(std::fabs(pe[1] - std::cos(8.0)) < 1e-6);  // j = 0: p = L / 2 = 8, i = 0
  }
  CHECK(files[0] == files[1]);
}

TEST_CASE("fp: a checkpoint whose gen_taus rows do not count the tokens is named with the numbers") {
  const Config c = read_fp_config(data("fp_small/config.yaml"));
  io::TensorMap sd = read_checkpoint(data("fp_small/model.safetensors"), c);
  auto& t = sd.at("model_decoder.dit.blocks.0.joint_attn.gen_taus.weight");
  t.shape[0] = 276;
  t.bytes.resize(std::size_t(276) * 80 * 4);
  try {
    weights_from_state_dict(c, sd, "m.safetensors", nullptr);
    FAIL("no error");
  } catch (const Error& e) {
    CHECK(std::string(e.what()) ==
          "m.safetensors: tensor 'model_decoder.dit.blocks.0.joint_attn.gen_taus.weight' has 276 rows, but tokens * "
          "heads = (61 + 9) * 4 = 280");
  }
}

TEST_CASE("fp config: interpolations are absolute, relative (one dot the containing node) and inside strings") {
  // ${.x}: one dot is the node that contains the key (model).
  std::string y = patched("  lane_num: 40\n  cfg_neighbor_num", "  lane_num: ${.neighbor_num_plus}\n  neighbor_num_plus: 40\n  cfg_neighbor_num");
  CHECK(parse_fp_config(y, "c.yaml").lane_num == 40);
  // ${..x}: two dots from model.model_encoder.lane_encoder.lane_points_num is model_encoder.
  y = patched("      lane_points_num: 20\n", "      lane_points_num: ${..lane_points}\n");
  y.insert(y.find("    lane_dim: 12"), "    lane_points: 20\n");
  CHECK(parse_fp_config(y, "c.yaml").lane_len == 20);
  // String interpolation: the scheduler's class name assembled from two keys.
  y = patched("        _target_: flow_matching.path.scheduler.CondOTScheduler",
              "        _target_: ${project_pkg}.path.scheduler.${sched_name}");
  y += "project_pkg: flow_matching\nsched_name: CondOTScheduler\n";
  CHECK(parse_fp_config(y, "c.yaml").hidden_dim == 80);
  // Lazy: resolvers the exporter does not read are never evaluated (the
  // golden config has ${oc.env:...} and ${now:...}).
  CHECK(slurp(data("fp_small/config.yaml")).find("${oc.env:") != std::string::npos);
  // A resolver on a key it reads is an error naming the key.
  CHECK(error_of(patched("  future_len: 80\n  action_len", "  future_len: ${oc.env:FUTURE}\n  action_len")) ==
        "config.yaml: 'model.future_len' needs the resolver '${oc.env:FUTURE}', which the exporter does not evaluate");
  CHECK(error_of(patched("  future_len: 80\n  action_len", "  future_len: ${model.nothing}\n  action_len")) ==
        "config.yaml: 'model.future_len' = '${model.nothing}': no key 'model.nothing'");
  CHECK(error_of(patched("  future_len: 80\n  action_len", "  future_len: ${.future_len}\n  action_len")) ==
        "config.yaml: 'model.future_len': interpolations nest deeper than 32 (a cycle?)");
  CHECK(error_of(patched("  future_len: 80\n  action_len", "  future_len: ${......x}\n  action_len")) ==
        "config.yaml: 'model.future_len': '${......x}' goes above the top of the config");
}

TEST_CASE("fp config: what the runtime does not implement is rejected with the numbers") {
  CHECK(error_of(patched("  neighbor_pred_num: 0\n  static_num", "  neighbor_pred_num: 3\n  static_num")) ==
        "config.yaml: model.neighbor_pred_num = 3, expected 0 (no predicted neighbours)");
  CHECK(error_of(patched("  model_type: x_start\n  flow_ode", "  model_type: velocity\n  flow_ode")) ==
        "config.yaml: model.model_type = 'velocity', expected 'x_start' (x1 prediction)");
  CHECK(error_of(patched("scheduler.CondOTScheduler", "scheduler.CosineScheduler")) ==
        "config.yaml: model.flow_ode.path.scheduler._target_ = 'flow_matching.path.scheduler.CosineScheduler', "
        "expected 'flow_matching.path.scheduler.CondOTScheduler' (x_t = t x1 + (1 - t) x0)");
  CHECK(error_of(patched("with_ego_history: false", "with_ego_history: true")) ==
        "config.yaml: model.model_encoder.with_ego_history = true, expected false");
  CHECK(error_of(patched("enable_attn_dist: true", "enable_attn_dist: false")) ==
        "config.yaml: model.model_decoder.enable_attn_dist is not true, expected true (the distance-biased attention)");
  CHECK(error_of(patched("act_pe_type: fixed_sin", "act_pe_type: learnable")) ==
        "config.yaml: model.model_decoder.act_pe_type = 'learnable', expected 'fixed_sin'");
  CHECK(error_of(patched("    lane_num: 40\n    lane_dim", "    lane_num: 41\n    lane_dim")) ==
        "config.yaml: model.model_encoder.lane_num = 41, expected 40 (model.lane_num)");
  CHECK(error_of(patched("  future_len: 80\n  action_len", "  future_len: 64\n  action_len")) ==
        "config.yaml: future_len = 64: expected 80 (Flow Planner's encoder counts its chunk tokens with the code default 80)");
  CHECK(error_of(patched("  action_overlap: 8\n  state_dim", "  action_overlap: 5\n  state_dim")) ==
        "config.yaml: future_len = 80 does not divide into chunks: (future_len - action_overlap) = 75 is not a positive "
        "multiple of action_len - action_overlap = 11");
  CHECK(error_of(patched("    sample_method: midpoint", "    sample_method: rk4")) ==
        "config.yaml: model.flow_ode.sample_method = 'rk4', expected 'midpoint' or 'euler'");
  CHECK(error_of(patched("  cfg_type: neighbors", "  cfg_type: route")) ==
        "config.yaml: model.cfg_type = 'route', expected 'neighbors' or 'lanes'");
  CHECK(error_of(patched("  assemble_method: average", "  assemble_method: max")) ==
        "config.yaml: model.assemble_method = 'max', expected 'average' or 'linear'");
  CHECK(error_of(patched("      hidden_dim: ${model.model_decoder.hidden_dim}", "      hidden_dim: 64")) ==
        "config.yaml: model.model_encoder.route_encoder.hidden_dim = 64, expected 80 (model.model_decoder.hidden_dim: "
        "the route condition is added to the time embedding)");
  CHECK(error_of(patched("    heads: 4\n", "    heads: 3\n")) ==
        "config.yaml: model.model_decoder.hidden_dim = 80 is not divisible by model.model_decoder.heads = 3");
  CHECK(error_of(patched("    depth: 2\n", "    depth: two\n")) ==
        "config.yaml: 'model.model_decoder.depth' must be an integer, got 'two'");
  CHECK(error_of("- a\n- b\n") == "config.yaml: expected a mapping at the top (Hydra's composed config)");
  CHECK(error_of("a: [1, 2\n").rfind("config.yaml: not valid YAML: ", 0) == 0);
}
