// dfp-codegen: writes kernel sets specialised to model sizes.
//
//   dfp-codegen -o DIR [-t TEMPLATES] [--isa LIST] MODEL...
//       MODEL = path.dfp | args=path/args.json | config=path/config.yaml | sizes=key=value,...
//
// It reads each model's graph (the model file's own, verified against the
// code when the file is opened; for args=, config= and sizes= the graph this code
// builds for those sizes), finds every linear site the blocks of
// runtime/blocks/ run (runtime/blocks/sites.inc) with its K, N and row
// count, chooses a register tile per site and ISA path with a cost model,
// and expands codegen/templates/ into
//   DIR/gen_set_<name>_<isa>.cpp  one blocks::KernelSet per model and ISA path (kernel-set.cc.in)
//   DIR/kernel_sets.inc           the X-macro list of the sets (kernel-sets.inc.in)
//   DIR/gen_linears.inc           the X-macro list of every fixed-shape kernel (gen-linears.inc.in)
//   DIR/registry.cpp              the table runtime/core/kernel_registry.cpp reads (registry.cc.in)
// The lists feed the registry, the tests and the benchmarks. Output is
// deterministic: the same inputs give the same bytes, so the build's
// copy_if_different leaves unchanged files alone.
#include <algorithm>
#include <filesystem>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "codegen/template.h"
#include "kernels/isa.h"
#include "model/config.h"
#include "model/graph.h"
#include "model/format.h"
#include "model/fp_config.h"
#include <dfp/error.h>
#include "runtime/blocks/sites.h"
#include "model/model_file.h"
#include "tools/common/cli.h"

#ifndef DFP_CODEGEN_TEMPLATES
#define DFP_CODEGEN_TEMPLATES "codegen/templates"
#endif

namespace {

// The templates: an installed copy's, share/dfp/codegen/templates beside the
// bin/ this executable is in (cmake/DfpInstall.cmake installs them), else the
// source tree's (DFP_CODEGEN_TEMPLATES: a build's own dfp-codegen).
std::string default_templates() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "dfp" / "codegen" / "templates";
    if (fs::exists(installed / "kernel-set.cc.in", ec)) return installed.string();
  }
  return DFP_CODEGEN_TEMPLATES;  // read_file names it when it is missing
}

using dfp::codegen::Row;
using dfp::codegen::Vars;
namespace blk = dfp::blocks;

// 3: the blocks of runtime/blocks/ on fixed-shape kernels per ISA path.
constexpr const char* kGenerator = "dfp-codegen 3";

const char* kUsage = R"(usage:
  dfp-codegen -o DIR [-t TEMPLATES] [--isa avx512,avx2] [--bf16] MODEL...
    MODEL is one of
      path/to/model.dfp          the graph of a model file
      args=path/to/args.json     the graph of a DFP or DP checkpoint's args.json sizes
      config=path/config.yaml    the graph of a Flow Planner checkpoint's .hydra/config.yaml sizes
      sizes=key=value,...        an architecture's defaults (arch=dfp|dp|fp, first; default dp)
                                 changed by the given sizes of include/dfp/sizes.inc (hidden_dim,
                                 num_heads, encoder_depth, decoder_depth, agent_num, ...)
  --bf16: also a set per model for bf16 models on the avx512 path with AVX512-BF16
  (<isa> avx512bf16: the linear layers on VDPBF16PS kernels, docs/precision.md).
  Writes DIR/gen_set_<name>_<isa>.cpp per model and ISA path (--names n0,n1,...:
  one name of [a-z0-9_] per model, default its position), DIR/kernel_sets.inc,
  DIR/gen_linears.inc and DIR/registry.cpp from the templates in TEMPLATES
  (default: the source tree's codegen/templates, else an installed copy's
  share/dfp/codegen/templates next to its bin/).
)";

// An ISA path the generator emits for: its vector width and register file.
struct Isa {
  const char* name;  // kernels::isa_name
  const char* id;    // an identifier
  const char* arch;  // the xsimd architecture alias of kernels/simd.h
  int lanes;         // floats per vector
  int registers;     // vector registers
  bool bf16 = false; // the linear layers on bf16 panels (VDPBF16PS), the rest as on `arch`
};
// The paths of kernels/isa.inc marked gen, whichever the host is (the build
// passes the ones its target compiles with --isa).
constexpr Isa kIsas[] = {
#define DFP_ISA_PATH(id, name, family, arch, flags, lanes, registers, generated) \
  DFP_ISA_GEN_##generated({name, #id, "arch_" #id, lanes, registers}, )
#include "kernels/isa.inc"
#undef DFP_ISA_PATH
};
// --bf16: the avx512 path with AVX512-BF16, for models whose linear layers are
// bf16 (docs/precision.md): a set of its own beside the fp32 avx512 set.
constexpr Isa kBf16Isa = {"avx512bf16", "avx512bf16", "arch_avx512", 16, 32, true};

dfp::Config parse_sizes(const std::string& spec) {
  dfp::Config c = dfp::default_config(dfp::Arch::dp);
  bool stride = false, first = true;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw dfp::Error("sizes: '" + item + "' is not key=value");
    const std::string k = item.substr(0, eq), v = item.substr(eq + 1);
    if (k == "arch") {
      // The architecture's defaults (dfp-export --random --arch's), so it comes first.
      if (!first) throw dfp::Error("sizes: arch must come before the sizes");
      if (v == "dfp") c = dfp::default_config(dfp::Arch::dfp);
      else if (v == "dp") c = dfp::default_config(dfp::Arch::dp);
      else if (v == "fp") c = dfp::default_config(dfp::Arch::fp);
      else throw dfp::Error("sizes: arch '" + v + "', expected dfp, dp or fp");
    } else if (const dfp::SizeField* f = dfp::find_size(k)) {
      c.*f->member = int(dfp::cli::parse_integer(v, "sizes: " + k, f->min, f->max));
      stride |= k == "chunk_stride";
    } else {
      throw dfp::Error("sizes: unknown size '" + k + "'");
    }
    first = false;
  }
  if (!stride) c.chunk_stride = c.chunk_len;
  dfp::set_default_normalizers(c);  // only sizes matter here; validate() wants them
  c.validate();
  return c;
}

struct Model {
  dfp::Config config;
  std::vector<dfp::BlockDesc> graph;
};

Model model_of(const std::string& arg) {
  if (arg.rfind("sizes=", 0) == 0) {
    dfp::Config c = parse_sizes(arg.substr(6));
    return {c, dfp::build_graph(c)};
  }
  if (arg.rfind("args=", 0) == 0) {
    dfp::Config c = dfp::read_args_json(arg.substr(5));
    c.validate();
    return {c, dfp::build_graph(c)};
  }
  if (arg.rfind("config=", 0) == 0) {
    dfp::Config c = dfp::read_fp_config(arg.substr(7));
    c.validate();
    return {c, dfp::build_graph(c)};
  }
  auto f = dfp::ModelFile::open(arg);
  return {f->config(), f->graph()};
}

std::string S(long v) { return std::to_string(v); }

// A float literal with exactly this value.
std::string hexfloat(float v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%af", double(v));
  return buf;
}

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw dfp::Error(path + ": cannot read the template");
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  if (!f) throw dfp::Error(path + ": cannot write");
}

// ---------------------------------------------------------------------------
// The shapes: every linear site of the graph's blocks with its K, N and rows.

struct Shape {
  std::string scope;  // Agents, Lanes, Route, Model
  blk::Site site;
  int rows;           // the template's row count key (0: at run time)
  int m, k, n;        // m: rows as a constant, 0 when known only at run time
  int ldb;            // tokens sites: the B side's row stride; 0: panels
  int col_unit;       // columns of the site's team slices / head ranges are multiples of this
  std::string note;
};

struct Shapes {
  std::vector<Shape> list;
  std::vector<int> decoder_rows;  // the row counts the denoiser calls the DiT blocks with
};

const char* scope_of(dfp::Stage s) {
  switch (s) {
    case dfp::Stage::agent_encoder: return "Agents";
    case dfp::Stage::lane_encoder: return "Lanes";
    case dfp::Stage::route_encoder: return "Route";
    default: return "Model";
  }
}

Shapes shapes_of(const Model& md) {
  const dfp::Config& c = md.config;
  Shapes out;
  const bool dfp_arch = c.arch == dfp::Arch::dfp;
  // DFP: one branch (w = 0 or 1, or one per member) or both; DP: P rows;
  // Flow Planner: the final layer's K chunks (one branch per call).
  out.decoder_rows = dfp_arch                  ? std::vector<int>{c.dfp_tokens(), 2 * c.dfp_tokens()}
                     : c.arch == dfp::Arch::fp ? std::vector<int>{c.fp_chunks()}
                                               : std::vector<int>{c.dp_agents()};
  std::set<std::string> seen;
  auto add = [&](const dfp::BlockDesc& b, blk::Site s, int rows, int m, int k, int n, int ldb, int unit) {
    const std::string scope = scope_of(b.stage);
    const std::string key = scope + "/" + blk::site_info(s).name + "/" + S(rows);
    if (!seen.insert(key).second) return;  // the same site of another block index: one kernel
    out.list.push_back({scope, s, rows, m, k, n, ldb, unit, b.name});
  };
  using blk::Site;
  using dfp::Role;
  for (const dfp::BlockDesc& b : md.graph) {
    const int D = c.hidden_dim, dh = b.heads ? b.width / b.heads : 0;
    switch (b.role) {
      case Role::channel_pre_project:
        add(b, Site::mix_pre_fc1, 0, b.tokens, b.width, b.hidden, 0, 1);
        add(b, Site::mix_pre_fc2, 0, b.tokens, b.hidden, b.out, 0, 1);
        break;
      case Role::token_pre_project:  // W . Z: rows = the MLP's widths, N = the item's channels (b.tokens)
        add(b, Site::mix_tok_pre_fc1, 0, b.hidden, b.width, b.tokens, b.tokens, 1);
        add(b, Site::mix_tok_pre_fc2, 0, b.out, b.hidden, b.tokens, b.tokens, 1);
        break;
      case Role::mixer:
        add(b, Site::mix_tok_fc1, 0, b.tokens, b.tokens, b.width, b.width, 1);
        add(b, Site::mix_tok_fc2, 0, b.tokens, b.tokens, b.width, b.width, 1);
        add(b, Site::mix_ch_fc1, 0, b.tokens, b.width, b.hidden, 0, 1);
        add(b, Site::mix_ch_fc2, 0, b.tokens, b.hidden, b.width, 0, 1);
        break;
      case Role::fusion_block:
      case Role::post_fusion:  // Flow Planner's PostFusion: the same block on its N tokens
        add(b, Site::fus_q, 0, 0, D, 3 * D, 0, dh);
        add(b, Site::fus_kv, 0, 0, D, 3 * D, 0, dh);
        add(b, Site::fus_out, 0, 0, D, D, 0, 1);
        add(b, Site::fus_fc1, 0, 0, D, 4 * D, 0, 1);
        add(b, Site::fus_fc2, 0, 0, 4 * D, D, 0, 1);
        break;
      case Role::dit_block:
        for (int r : out.decoder_rows) {
          add(b, Site::dit_qkv, r, r, D, 3 * D, 0, dh);
          add(b, Site::dit_out, r, r, D, D, 0, 1);
          add(b, Site::dit_cross_q, r, r, D, 3 * D, 0, dh);
          add(b, Site::dit_fc1, r, r, D, 4 * D, 0, 1);
          add(b, Site::dit_fc2, r, r, 4 * D, D, 0, 1);
          if (dfp_arch) {
            add(b, Site::dit_cross_out, r, r, D, D, 0, 1);
          } else {
            add(b, Site::dp_cross_out, r, r, D, D, 0, 1);
            add(b, Site::dp_mlp2_fc1, r, r, D, 4 * D, 0, 1);
            add(b, Site::dp_mlp2_fc2, r, r, 4 * D, D, 0, 1);
          }
        }
        break;
      case Role::final_layer:
        for (int r : out.decoder_rows) {
          add(b, Site::fin_proj1, r, r, D, 4 * D, 0, 1);
          add(b, Site::fin_proj4, r, r, 4 * D, b.out, 0, 1);
        }
        break;
      case Role::preproj:
        add(b, Site::pre_fc1, 0, 0, b.width, b.hidden, 0, 1);
        add(b, Site::pre_fc2, 0, 0, b.hidden, b.out, 0, 1);
        break;
      case Role::mmdit_block: {
        // Context modalities width E (agents + static and lanes: one site, a
        // kernel per row count), the trajectory chunks D; Q, K, V width I = D;
        // gen_taus over all N tokens. Every row count is the model's.
        const int E = c.encoder_width(), I = b.width, K = c.fp_chunks(), N = b.tokens;
        for (int r : {c.agent_num + c.static_objects_num, c.lane_num}) {
          add(b, Site::mm_ctx_qkv, r, r, E, 3 * I, 0, 1);
          add(b, Site::mm_ctx_out, r, r, I, E, 0, 1);
          add(b, Site::mm_ctx_fc1, r, r, E, 4 * E, 0, 1);
          add(b, Site::mm_ctx_fc2, r, r, 4 * E, E, 0, 1);
        }
        add(b, Site::mm_traj_qkv, K, K, D, 3 * I, 0, 1);
        add(b, Site::mm_taus, N, N, I, N * b.heads, 0, 1);
        add(b, Site::mm_traj_out, K, K, I, D, 0, 1);
        add(b, Site::mm_traj_fc1, K, K, D, 4 * D, 0, 1);
        add(b, Site::mm_traj_fc2, K, K, 4 * D, D, 0, 1);
        break;
      }
      case Role::modality_in_proj:  // agents + static, or lanes: b.tokens rows
        add(b, Site::fp_in_proj, b.tokens, b.tokens, b.width, b.out, 0, 1);
        break;
      case Role::pooled_mlp:
        add(b, Site::fp_pool_fc1, 0, 0, b.width, b.hidden, 0, 1);
        add(b, Site::fp_pool_fc2, 0, 0, b.hidden, b.out, 0, 1);
        break;
      default: break;  // the ops outside the blocks run the run-time-sized kernels
    }
  }
  return out;
}

// ---------------------------------------------------------------------------
// The register tile of a shape on an ISA: the (MR, NV) of least estimated
// cycles. Per k a tile issues MR * NV fmas on two fma pipes and MR + NV loads
// on two load ports; a tile also pays its epilogue and loop entry. Rows known
// only at run time are costed per row over whole tiles, as if many.

struct Tile {
  int mr, nv;
};

// bf16 (VDPBF16PS on k-pair panels): per pair of k a tile issues MR * NV
// VDPBF16PS and MR + NV loads; each accumulator's chain waits for its last
// VDPBF16PS, about 6.5 cycles a step here (issue 26's probe: 12 independent
// accumulators reach 1.84x the fp32 FMA rate, 24 reach 2.0x: 12 / 2 / 0.92).
constexpr double kBf16ChainCycles = 6.5;

double tile_cost(int m, int n, int k, int w, Tile t, bool bf16) {
  auto one = [&](int mr, int nv) {
    if (bf16)
      return double((k + 1) / 2) * std::max({mr * nv / 2.0, (mr + nv) / 2.0, kBf16ChainCycles}) + 2.0 * mr * nv + 24.0;
    return double(k) * std::max({mr * nv / 2.0, (mr + nv) / 2.0, 1.0}) + 2.0 * mr * nv + 24.0;
  };
  const int rows = m ? m : t.mr, vectors = n / w;
  double cost = 0;
  for (int r = 0; r < rows; r += t.mr) {
    const int mr = std::min(t.mr, rows - r);
    int v = 0;
    for (; v + t.nv <= vectors; v += t.nv) cost += one(mr, t.nv);
    for (; v < vectors; ++v) cost += one(mr, 1);
  }
  return m ? cost : cost / rows;
}

// bf16: the tile of a bf16 kernel (a panels site of an avx512bf16 set).
Tile choose_tile(const Shape& s, const Isa& isa, bool bf16) {
  Tile best{1, 1};
  double best_cost = 0;
  for (int nv = 1; nv <= 4; ++nv)
    for (int mr = 1; mr <= 12; ++mr) {
      // Accumulators in at most 3/4 of the registers (24 of 32, 12 of 16), so the
      // B vectors, the broadcast and the addresses never spill.
      if (mr * nv > isa.registers * 3 / 4 || mr * nv + nv + 1 > isa.registers - 1) continue;
      if (s.ldb == 0 && nv * isa.lanes % 16 != 0) continue;  // a block of panels is whole panels
      const Tile t{mr, nv};
      const double cost = tile_cost(s.m, s.n, s.k, isa.lanes, t, bf16);
      if (best_cost == 0 || cost < best_cost - 1e-9 || (std::abs(cost - best_cost) < 1e-9 && mr > best.mr)) {
        best = t;
        best_cost = cost;
      }
    }
  return best;
}

// A fixed-shape kernel needs whole vectors: N, and every column range the
// block asks for (head groups: multiples of dh), in multiples of the lanes.
bool fits(const Shape& s, const Isa& isa) {
  return s.n % 16 == 0 && s.n % isa.lanes == 0 && s.col_unit % 1 == 0 &&
         (s.col_unit == 1 || s.col_unit % isa.lanes == 0) && (s.ldb == 0 || s.ldb % isa.lanes == 0);
}

const char* act_name(dfp::kernels::Act a) {
  switch (a) {
    case dfp::kernels::Act::gelu_erf: return "gelu_erf";
    case dfp::kernels::Act::gelu_tanh: return "gelu_tanh";
    case dfp::kernels::Act::silu: return "silu";
    default: return "none";
  }
}

// ---------------------------------------------------------------------------

struct Emitted {
  std::string file;
  std::vector<Row> linears;  // gen_linears.inc's rows (templates/gen-linears.inc.in)
};

Emitted emit_set(const Model& md, const Shapes& sh, const std::string& index, const Isa& isa, const std::string& templ) {
  const dfp::Config& c = md.config;
  Vars v;
  v.values["GENERATOR"] = kGenerator;
  v.values["SIGNATURE"] = c.signature();
  v.values["INDEX"] = index;
  v.values["ISA"] = isa.name;
  v.values["ISA_ID"] = isa.id;
  v.values["ARCH"] = isa.arch;
  v.values["FLAGS"] = isa.bf16 ? std::string("the avx512 flags of kernels/CMakeLists.txt and -mavx512bf16")
                               : std::string("the ") + isa.name + " flags of kernels/CMakeLists.txt";
  v.values["BF16"] = isa.bf16 ? "1" : "";
  v.values["W"] = S(isa.lanes);
  v.values["D"] = S(c.hidden_dim);
  v.values["HEADS"] = S(c.num_heads);
  v.values["NC"] = S(c.context_tokens());
  v.values["SCALE"] = hexfloat(float(1.0 / std::sqrt(double(c.hidden_dim / c.num_heads))));
  v.values["BLOCK"] = c.arch == dfp::Arch::dfp ? "dfp_dit_block" : "dp_dit_block";
  v.values["FP"] = c.arch == dfp::Arch::fp ? "1" : "";
  if (c.arch == dfp::Arch::fp) {
    v.values["FP_R0"] = S(c.agent_num + c.static_objects_num);
    v.values["FP_R1"] = S(c.lane_num);
    v.values["FP_R2"] = S(c.fp_chunks());
    v.values["FP_N"] = S(c.fp_tokens());
  }
  for (int r : sh.decoder_rows) v.lists["ROWS"].push_back({{"rows", S(r)}});
  struct ScopeDesc {
    const char* name;
    const char* title;
  };
  const ScopeDesc scopes[] = {{"Agents", "The agents' mixer encoder"},
                              {"Lanes", "The lanes' mixer encoder"},
                              {"Route", "The route encoder"},
                              {"Model", c.arch == dfp::Arch::fp
                                            ? "The MMDiT blocks, the decoder tail (PostFusion), the final layer and preproj"
                                            : "The fusion blocks, the DiT blocks, the final layer and preproj"}};
  Emitted e;
  for (const ScopeDesc& sc : scopes) {
    const std::string list = std::string("SHAPES_") + sc.name;
    v.lists["SCOPES"].push_back({{"name", sc.name}, {"title", sc.title}, {"list", list}});
    auto& rows = v.lists[list];
    for (const Shape& s : sh.list) {
      if (s.scope != sc.name || !fits(s, isa)) continue;
      const blk::SiteInfo& info = blk::site_info(s.site);
      const bool bf16 = isa.bf16 && s.ldb == 0;  // the token MLPs' weights stay fp32 (docs/precision.md)
      const Tile t = choose_tile(s, isa, bf16);
      Row r{{"site", info.name},
            {"rows", S(s.rows)},
            {"M", S(s.m)},
            {"K", S(s.k)},
            {"N", S(s.n)},
            {"MR", S(t.mr)},
            {"NV", S(t.nv)},
            {"a", info.a_side == blk::ASide::layernorm ? "layernorm" : "rows"},
            {"act", act_name(info.act)},
            {"store", info.store == blk::Store::store        ? "store"
                      : info.store == blk::Store::accumulate ? "accumulate"
                                                             : "gated"},
            {"ldb", S(s.ldb)},
            {"bf16", bf16 ? ", true" : ""},
            {"note", s.note + (s.m ? ", " + S(s.m) + " rows" : ", rows at run time")}};
      Row l = r;  // the set's row, and which set and scope it is in
      l["set"] = index;
      l["isa"] = isa.id;
      l["scope"] = sc.name;
      e.linears.push_back(std::move(l));
      rows.push_back(std::move(r));
    }
  }
  auto mixer = [&](const char* name, const char* fn, const char* title, int steps, int features, int tokens,
                   int channels) {
    v.lists["MIXERS"].push_back({{"name", name},
                                 {"fn", fn},
                                 {"title", title},
                                 {"steps", S(steps)},
                                 {"features", S(features)},
                                 {"tokens", S(tokens)},
                                 {"channels", S(channels)}});
  };
  mixer("Agents", "agents", "The agents", c.time_len, 9, agent_mixer(c).tokens, agent_mixer(c).channels);
  mixer("Lanes", "lanes", "The lanes", c.lane_len, 8, lane_mixer(c).tokens, lane_mixer(c).channels);
  mixer("Route", "route", "The route", c.route_num * c.route_len, 4, route_mixer(c).tokens, route_mixer(c).channels);
  e.file = dfp::codegen::expand(templ, v, "codegen/templates/kernel-set.cc.in");
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::string dir, templates = default_templates();
    std::vector<std::string> models, isas, names;
    bool bf16 = false;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--help" || a == "-h") {
        std::cout << kUsage;
        return 0;
      }
      if (a == "--bf16") {
        bf16 = true;
        continue;
      }
      if (a == "-o" || a == "-t" || a == "--isa" || a == "--names") {
        if (++i == argc) throw dfp::Error(a + " needs a value");
        if (a == "-o") dir = argv[i];
        else if (a == "-t") templates = argv[i];
        else if (a == "--names") {
          std::stringstream ss(argv[i]);
          std::string x;
          while (std::getline(ss, x, ',')) names.push_back(x);
        } else {
          std::stringstream ss(argv[i]);
          std::string x;
          while (std::getline(ss, x, ',')) isas.push_back(x);
        }
      } else {
        models.push_back(a);
      }
    }
    if (dir.empty() || models.empty()) {
      std::cerr << kUsage;
      return 2;
    }
    std::vector<const Isa*> paths;
    for (const Isa& isa : kIsas)
      if (isas.empty() || std::find(isas.begin(), isas.end(), isa.name) != isas.end()) paths.push_back(&isa);
    for (const std::string& x : isas)
      if (std::none_of(std::begin(kIsas), std::end(kIsas), [&](const Isa& i) { return x == i.name; }))
        throw dfp::Error("--isa: '" + x + "' is not a path the generator emits for (kernels/isa.inc's gen paths)");
    if (bf16) {
      if (std::none_of(paths.begin(), paths.end(), [](const Isa* i) { return std::string(i->name) == "avx512"; }))
        throw dfp::Error("--bf16: the avx512bf16 sets extend the avx512 path, which --isa leaves out");
      paths.push_back(&kBf16Isa);
    }
    // A set's name (its file gen_set_<name>_<isa>.cpp and its namespace): the
    // caller's, so that adding a model changes no other set's file (the build
    // names each after its model argument); else its position in the list.
    if (!names.empty() && names.size() != models.size())
      throw dfp::Error("--names: " + std::to_string(names.size()) + " names for " + std::to_string(models.size()) +
                       " models, expected one per model");
    for (const std::string& n : names)
      if (n.empty() || !std::all_of(n.begin(), n.end(), [](char ch) {
            return (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_';
          }))
        throw dfp::Error("--names: '" + n + "' is not a name of [a-z0-9_]");
    if (names.empty())
      for (std::size_t i = 0; i < models.size(); ++i) names.push_back(S(long(i)));
    const std::string templ = read_file(templates + "/kernel-set.cc.in");
    const std::string stamp = std::string("// generated by ") + kGenerator + ", do not edit.\n";
    // kernel_sets.inc, gen_linears.inc and registry.cpp: their templates with
    // the sets and their kernels.
    Vars lists;
    lists.values["GENERATOR"] = kGenerator;
    std::vector<Row>& sets = lists.lists["SETS"];
    std::vector<Row>& linears = lists.lists["LINEARS"];
    std::set<std::string> seen;
    for (std::size_t i = 0; i < models.size(); ++i) {
      const Model md = model_of(models[i]);
      const std::string sig = md.config.signature();
      const bool dup = !seen.insert(sig).second;
      const Shapes sh = shapes_of(md);
      for (const Isa* isa : paths) {
        const std::string file = dir + "/gen_set_" + names[i] + "_" + isa->id + ".cpp";
        if (dup) {
          write(file, stamp + "// " + sig + ": already generated by an earlier model of the list.\n");
          continue;
        }
        Emitted e = emit_set(md, sh, names[i], *isa, templ);
        write(file, e.file);
        sets.push_back({{"name", names[i]}, {"isa", isa->id}, {"signature", sig}});
        for (Row& l : e.linears) linears.push_back(std::move(l));
      }
      std::cout << "dfp-codegen: " << sig << (dup ? " (duplicate, skipped)" : "") << " -> gen_set_" << names[i] << "_*.cpp\n";
    }
    const std::pair<const char*, const char*> outputs[] = {
        {"kernel-sets.inc.in", "kernel_sets.inc"}, {"gen-linears.inc.in", "gen_linears.inc"}, {"registry.cc.in", "registry.cpp"}};
    for (const auto& [in, out] : outputs)
      write(dir + "/" + out, dfp::codegen::expand(read_file(templates + "/" + in), lists, std::string("codegen/templates/") + in));
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "dfp-codegen: " << e.what() << "\n";
    return 1;
  }
}
