// dfp-codegen: writes C++ kernels specialised to one model's sizes.
//
//   dfp-codegen -o DIR  MODEL...       MODEL = path.dfp | args=path/args.json | sizes=key=value,...
//
// For each model i it writes DIR/gen_set_<i>.cpp (one KernelSet: the DiT
// block, the final layer, the mixer token-MLP item, the encoder's fusion
// block, every size a constexpr),
// then DIR/kernel_sets.inc (the X-macro list of the sets, which feeds the
// registry, the tests and the benchmarks) and DIR/registry.cpp (the
// dfp::gen::detail::kSets table). Fusion is decided here, from the sizes,
// never at run time. Output is deterministic: the same inputs give the same
// bytes, so the build's copy_if_different leaves unchanged files alone.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "model/config.h"
#include "model/graph.h"
#include "model/format.h"
#include "model/io/error.h"
#include "model/model_file.h"
#include "tools/common/cli.h"

namespace {

constexpr const char* kGenerator = "dfp-codegen 2";  // 2: cross-attention over K^T (DitCall::kt), row-bias epilogues

const char* kUsage = R"(usage:
  dfp-codegen -o DIR MODEL...
    MODEL is one of
      path/to/model.dfp          the sizes of a model file
      args=path/to/args.json     the sizes of a checkpoint's args.json
      sizes=key=value,...        Config defaults changed by the given sizes
                                 (arch=dfp|dp and the sizes of model/sizes.inc: hidden_dim,
                                 num_heads, encoder_depth, decoder_depth, agent_num, ...)
  Writes DIR/gen_set_<i>.cpp per model, DIR/kernel_sets.inc and DIR/registry.cpp.
)";

dfp::Config parse_sizes(const std::string& spec) {
  dfp::Config c;
  bool stride = false;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw dfp::Error("sizes: '" + item + "' is not key=value");
    const std::string k = item.substr(0, eq), v = item.substr(eq + 1);
    if (k == "arch") {
      if (v == "dfp") c.arch = dfp::Arch::dfp;
      else if (v == "dp") c.arch = dfp::Arch::dp;
      else throw dfp::Error("sizes: arch '" + v + "', expected dfp or dp");
    } else if (const dfp::SizeField* f = dfp::find_size(k)) {
      c.*f->member = int(dfp::cli::parse_integer(v, "sizes: " + k, f->min, f->max));
      stride |= k == "chunk_stride";
    } else {
      throw dfp::Error("sizes: unknown size '" + k + "'");
    }
  }
  if (!stride) c.chunk_stride = c.chunk_len;
  if (c.arch == dfp::Arch::dfp) c.predicted_neighbor_num = 0;  // as dfp-export --random
  dfp::set_default_normalizers(c);  // only sizes matter here; validate() wants them
  c.validate();
  return c;
}

dfp::Config config_of(const std::string& arg) {
  if (arg.rfind("sizes=", 0) == 0) return parse_sizes(arg.substr(6));
  if (arg.rfind("args=", 0) == 0) {
    dfp::Config c = dfp::read_args_json(arg.substr(5));
    c.validate();
    return c;
  }
  return dfp::ModelFile::open(arg)->config();
}

// A float literal with exactly this value.
std::string hexfloat(float v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%af", double(v));
  return buf;
}

// The text of one generated file, indented by the code itself.
class Out {
 public:
  Out& line(const std::string& s = "") {
    if (s.empty()) {
      text_ += "\n";
      return *this;
    }
    int close = 0;
    while (close < int(s.size()) && s[std::size_t(close)] == '}') ++close;
    const int ind = std::max(0, depth_ - close);
    text_ += std::string(std::size_t(ind) * 2, ' ') + s + "\n";
    // Namespaces do not indent.
    if (s.rfind("namespace", 0) == 0 || s.rfind("}  // namespace", 0) == 0) return *this;
    for (char ch : s) depth_ += ch == '{' ? 1 : ch == '}' ? -1 : 0;
    return *this;
  }
  // A comment block, wrapped at the current indentation.
  Out& comment(const std::string& s) {
    std::stringstream ss(s);
    std::string l;
    while (std::getline(ss, l)) line(l.empty() ? "//" : "// " + l);
    return *this;
  }
  const std::string& str() const { return text_; }

 private:
  std::string text_;
  int depth_ = 0;
};

std::string S(long v) { return std::to_string(v); }

// Row block of a fused LayerNorm -> GEMM: the rows normalised into one L1
// tile before the GEMM streams the weights over them. At most the GEMM's
// widest register tile (12 rows), and the tile within 48 KiB.
int row_block(int rows, int k) {
  int rb = std::min(rows, 12);
  rb = std::min(rb, std::max(1, 49152 / (4 * k)));
  return std::max(1, rb);
}

struct Sizes {
  dfp::Config c;
  std::string sig;
  int D, heads, dh, Nc, N, tok, H4, A;
  bool dfp;
  std::vector<int> row_counts;  // the row counts the denoiser calls with
  float scale;
  struct MixerShape {
    int tokens, channels, hidden;
    bool operator<(const MixerShape& o) const {
      return std::tie(tokens, channels, hidden) < std::tie(o.tokens, o.channels, o.hidden);
    }
  };
  std::set<MixerShape> mixers;
};

Sizes sizes_of(const dfp::Config& c) {
  Sizes s;
  s.c = c;
  s.sig = c.signature();
  s.D = c.hidden_dim;
  s.heads = c.num_heads;
  s.dh = s.D / s.heads;
  s.Nc = c.context_tokens();
  s.dfp = c.arch == dfp::Arch::dfp;
  s.N = c.denoiser_tokens();
  s.tok = c.token_dim();
  s.H4 = 4 * s.D;
  s.A = (s.dfp ? 9 : 6) * s.D;
  // As the executor computes it: float(1 / sqrt(double(dh))).
  s.scale = float(1.0 / std::sqrt(double(s.dh)));
  if (s.dfp) s.row_counts = {s.N, 2 * s.N};
  else s.row_counts = {s.N};
  for (const dfp::BlockDesc& b : dfp::build_graph(c))
    if (b.kind == dfp::BlockKind::mixer) s.mixers.insert({b.tokens, b.width, b.tokens});
  return s;
}

// ---------------------------------------------------------------------------
// Emitters

void emit_header(Out& o, const Sizes& s, int index) {
  o.comment("generated by dfp-codegen, do not edit.\n"
            "Generator: " + std::string(kGenerator) + "\n"
            "Model signature: " + s.sig + "\n"
            "Regenerate: cmake -DDFP_KERNEL_MODELS=<model.dfp;...> (docs/codegen.md).");
  o.line();
  o.line("#include <algorithm>");
  o.line("#include <atomic>");
  o.line("#include <cstddef>");
  o.line("#include <cstdint>");
  o.line();
  o.line("#include \"kernels/kernels.h\"");
  o.line("#include \"runtime/generated.h\"");
  o.line();
  o.line("namespace dfp::gen::set" + S(index) + " {");
  o.line();
  o.comment("Calls of this set's fusion_block since start-up: lets a test prove that\n"
            "the executor took the generated fusion block (tests/codegen).");
  o.line("extern std::atomic<std::uint64_t> fusion_block_calls;");
  o.line("std::atomic<std::uint64_t> fusion_block_calls{0};");
  o.line();
  o.line("namespace {");
  o.line();
  o.line("using kernels::Act;");
  o.line("using kernels::Epilogue;");
  o.line();
  o.comment("Sizes of " + s.sig + ".");
  o.line("[[maybe_unused]] constexpr int kD = " + S(s.D) + ";         // hidden_dim");
  o.line("[[maybe_unused]] constexpr int kHeads = " + S(s.heads) + ";      // num_heads");
  o.line("[[maybe_unused]] constexpr int kDh = " + S(s.dh) + ";        // D / heads");
  o.line("[[maybe_unused]] constexpr int kH4 = " + S(s.H4) + ";       // MLP hidden, 4D");
  o.line("[[maybe_unused]] constexpr int kNc = " + S(s.Nc) + ";       // context tokens (cross-attention keys, encoder tokens)");
  o.line("[[maybe_unused]] constexpr int kTokens = " + S(s.N) + ";     // denoiser tokens per branch");
  o.line("[[maybe_unused]] constexpr int kTokenDim = " + S(s.tok) + ";  // final layer output width");
  o.line("[[maybe_unused]] constexpr int kAda = " + S(s.A) + ";      // modulation table row: " + (s.dfp ? "9" : "6") + " x D");
  o.line("[[maybe_unused]] constexpr float kScale = " + hexfloat(s.scale) + ";  // 1 / sqrt(dh)");
  o.line("[[maybe_unused]] constexpr float kEps = 1e-5f;");
  o.line("[[maybe_unused]] constexpr int kAlign = kernels::kPackAlign;");
  o.line();
  o.comment("adaLN on the A side of a GEMM: rows [r0, r1) of h normalised into the L1\n"
            "tile, then modulated by their table row (z * (1 + scale) + shift);\n"
            "rows sharing a table row go through one LayerNorm call. Unmodulated\n"
            "when table is null.");
  o.line("inline void norm_rows(int r0, int r1, const float* h, int ld, int n, const rt::Norm& w, const float* table,");
  o.line("                      int table_ld, int shift, const int* rowt, float* tile) {");
  o.line("if (!table) {");
  o.line("kernels::layernorm(r1 - r0, n, h + std::size_t(r0) * ld, ld, w.w, w.b, kEps, nullptr, nullptr, 0, tile, n);");
  o.line("return;");
  o.line("}");
  o.line("for (int a = r0; a < r1;) {");
  o.line("int b = a + 1;");
  o.line("while (b < r1 && rowt[b] == rowt[a]) ++b;");
  o.line("const float* row = table + std::size_t(rowt[a]) * table_ld;");
  o.line("kernels::layernorm(b - a, n, h + std::size_t(a) * ld, ld, w.w, w.b, kEps, row + shift, row + shift + n, 0,");
  o.line("                   tile + std::size_t(a - r0) * n, n);");
  o.line("a = b;");
  o.line("}");
  o.line("}");
  o.line();
}

// One fused "LayerNorm(+adaLN) -> GEMM columns" step inside a thread's share.
// gemms: list of (weight expr, y expr, ldy, epilogue expr, column begin expr, column end expr).
struct GemmOut {
  std::string w, y, ldy, ep, n0, n1;
};
void emit_norm_gemm(Out& o, int rows_bound_k, const std::string& rows, const std::string& h, const std::string& norm,
                    const std::string& table, const std::string& shift, const std::string& K,
                    const std::vector<GemmOut>& gemms, int rb) {
  (void)rows_bound_k;
  o.line("alignas(64) float tile[" + S(rb) + " * " + K + "];");
  o.line("for (int r0 = 0; r0 < " + rows + "; r0 += " + S(rb) + ") {");
  o.line("const int r1 = std::min(" + rows + ", r0 + " + S(rb) + ");");
  o.line("norm_rows(r0, r1, " + h + ", " + K + ", " + K + ", " + norm + ", " + table + ", c.table_ld, " + shift +
         ", c.rowt, tile);");
  for (const auto& g : gemms)
    o.line("kernels::gemm(r1 - r0, tile, " + K + ", " + g.w + ", " + g.ep + ", " + g.y + " + std::size_t(r0) * " +
           g.ldy + ", " + g.ldy + ", " + g.n0 + ", " + g.n1 + ");");
  o.line("}");
}

void emit_dit(Out& o, const Sizes& s) {
  const int maxrows = s.row_counts.back();
  const int rbD = row_block(maxrows, s.D);
  const int rbH = row_block(maxrows, s.H4);
  (void)rbH;
  o.comment(std::string("DiT block (") + (s.dfp ? "DFP, adaLN-Zero" : "DP") + "), kRows = branches x tokens rows of h.\n"
            "Six team steps, each split by heads or output columns (never inside a\n"
            "reduction, so 1 and 2 threads give the same bits):\n" +
            (s.dfp ? std::string(
                         " 1. norm1 + adaLN(shift1, scale1) on the GEMM's A side -> fused QKV GEMM\n"
                         "    (this thread's heads' Q, K and V columns) -> self-attention of those\n"
                         "    heads per branch (scores, softmax, PV in one kernel call per head);\n"
                         " 2. out_proj with h += gate1 * (.) in the GEMM epilogue, by columns;\n"
                         " 3. norm2 + adaLN(shift2, scale2) -> Q GEMM of this thread's heads ->\n"
                         "    cross-attention over the plan's cached K^T and V of C (attention_kt);\n"
                         " 4. cross out_proj, h += gate2 * (.) in the epilogue, by columns;\n"
                         " 5. norm3 + adaLN(shift3, scale3) -> fc1, bias + GELU_tanh epilogue;\n"
                         " 6. fc2, h += gate3 * (.) in the epilogue, by columns.")
                   : std::string(
                         " 1. norm1 + adaLN(shift_msa, scale_msa) on the GEMM's A side -> fused\n"
                         "    QKV GEMM of this thread's heads -> masked self-attention of those heads;\n"
                         " 2. out_proj, h += gate_msa * (.) in the epilogue, by columns;\n"
                         " 3. norm2 + adaLN(shift_mlp, scale_mlp) -> mlp1.fc1, bias + GELU_tanh epilogue;\n"
                         " 4. mlp1.fc2, h += gate_mlp * (.) in the epilogue, by columns;\n"
                         " 5. norm3 -> cross Q GEMM of this thread's heads -> cross-attention over\n"
                         "    the cached K^T and V (attention_kt); then out_proj storing h (no\n"
                         "    residual), by columns;\n"
                         " 6. norm4 -> mlp2.fc1 (GELU_tanh) by columns; mlp2.fc2 storing h.")) +
            "\nNo normalised copy of h goes through memory: each thread normalises\n"
            "blocks of " + S(rbD) + " rows into a stack tile.");
  o.line("template <int kRows>");
  o.line("void dit_block_rows(const DitCall& c) {");
  o.line("const rt::DitBlock& w = *c.w;");
  o.line("Team& team = *c.team;");
  o.line("float* const h = c.h;");
  if (!s.dfp) {
    o.comment("DP: one time per call, every row's modulation is table row rowt[0].");
    o.line("const float* const mod = c.table + std::size_t(c.rowt[0]) * c.table_ld;");
  }
  o.line("Epilogue plain;");
  o.line("Epilogue act;");
  o.line("act.act = Act::gelu_tanh;");
  auto gate_ep = [&](const std::string& name, const std::string& gate, const std::string& ldg) {
    o.line("Epilogue " + name + ";");
    o.line(name + ".gate = " + gate + ";");
    o.line(name + ".ldg = " + ldg + ";");
    o.line(name + ".accumulate = true;");
  };
  if (s.dfp) {
    gate_ep("gate1", "c.gates", "3 * kD");
    gate_ep("gate2", "c.gates + kD", "3 * kD");
    gate_ep("gate3", "c.gates + 2 * kD", "3 * kD");
  } else {
    gate_ep("gate1", "mod + 2 * kD", "0");
    gate_ep("gate2", "mod + 5 * kD", "0");
  }
  o.line("constexpr long kProj = long(kRows) * kD * kD;");
  o.line();

  // Step: norm -> QKV -> self attention.
  o.comment("1. norm1 -> QKV (this thread's heads) -> self-attention.");
  o.line("team.split(kHeads, 1, 3 * kProj + 2L * kRows * kRows * kD, [&](int h0, int h1, int th) {");
  emit_norm_gemm(o, 0, "kRows", "h", "w.norm1", "c.table", "0", "kD",
                 {{"w.attn.in.p", "c.qkv", "3 * kD", "plain", "h0 * kDh", "h1 * kDh"},
                  {"w.attn.in.p", "c.qkv", "3 * kD", "plain", "kD + h0 * kDh", "kD + h1 * kDh"},
                  {"w.attn.in.p", "c.qkv", "3 * kD", "plain", "2 * kD + h0 * kDh", "2 * kD + h1 * kDh"}},
                 rbD);
  if (s.dfp) {
    o.line("for (int g = 0; g < kRows / kTokens; ++g) {");
    o.line("const float* q = c.qkv + std::size_t(g) * kTokens * 3 * kD;");
    o.line("for (int hd = h0; hd < h1; ++hd)");
    o.line("  kernels::attention(kTokens, kTokens, kHeads, kDh, kScale, q, 3 * kD, q + kD, 3 * kD, q + 2 * kD, 3 * kD,");
    o.line("                     nullptr, c.o + std::size_t(g) * kTokens * kD, kD, hd, hd + 1, c.attn_scratch[th]);");
    o.line("}");
  } else {
    o.line("for (int hd = h0; hd < h1; ++hd)");
    o.line("  kernels::attention(kRows, kRows, kHeads, kDh, kScale, c.qkv, 3 * kD, c.qkv + kD, 3 * kD, c.qkv + 2 * kD,");
    o.line("                     3 * kD, c.key_mask, c.o, kD, hd, hd + 1, c.attn_scratch[th]);");
  }
  o.line("});");
  o.comment("2. out_proj, h += gate * (.), by columns.");
  o.line("team.split(kD, kAlign, kProj, [&](int n0, int n1, int) {");
  o.line("kernels::gemm(kRows, c.o, kD, w.attn.out.p, gate1, h, kD, n0, n1);");
  o.line("});");

  auto cross = [&](const std::string& norm, const std::string& table, const std::string& shift, const std::string& ep) {
    o.line("team.split(kHeads, 1, kProj + 2L * kRows * kNc * kD, [&](int h0, int h1, int th) {");
    emit_norm_gemm(o, 0, "kRows", "h", norm, table, shift, "kD",
                   {{"w.cross.in.p", "c.q", "kD", "plain", "h0 * kDh", "h1 * kDh"}}, rbD);
    o.line("kernels::attention_kt(kRows, kNc, kDh, kScale, c.q, kD, c.kt, c.ldkt, c.kv + 2 * kD, 3 * kD, c.o, kD, h0, h1,");
    o.line("                      c.attn_scratch[th]);");
    o.line("});");
    o.line("team.split(kD, kAlign, kProj, [&](int n0, int n1, int) {");
    o.line("kernels::gemm(kRows, c.o, kD, w.cross.out.p, " + ep + ", h, kD, n0, n1);");
    o.line("});");
  };
  auto mlp = [&](const std::string& m, const std::string& norm, const std::string& table, const std::string& shift,
                 const std::string& ep) {
    o.line("team.split(kH4, kAlign, 4 * kProj, [&](int n0, int n1, int) {");
    emit_norm_gemm(o, 0, "kRows", "h", norm, table, shift, "kD",
                   {{"w." + m + ".fc1.p", "c.hidden", "kH4", "act", "n0", "n1"}}, rbD);
    o.line("});");
    o.line("team.split(kD, kAlign, 4 * kProj, [&](int n0, int n1, int) {");
    o.line("kernels::gemm(kRows, c.hidden, kH4, w." + m + ".fc2.p, " + ep + ", h, kD, n0, n1);");
    o.line("});");
  };
  if (s.dfp) {
    o.comment("3-4. norm2 -> cross Q -> cross-attention over the cached K/V; out_proj, h += gate2 * (.).");
    cross("w.norm2", "c.table", "3 * kD", "gate2");
    o.comment("5-6. norm3 -> fc1 + bias + GELU_tanh; fc2, h += gate3 * (.).");
    mlp("mlp", "w.norm3", "c.table", "6 * kD", "gate3");
  } else {
    o.comment("3-4. norm2 -> mlp1.fc1 + bias + GELU_tanh; mlp1.fc2, h += gate_mlp * (.).");
    mlp("mlp", "w.norm2", "c.table", "3 * kD", "gate2");
    o.comment("5. norm3 -> cross Q -> cross-attention; out_proj stores h (no residual).");
    cross("w.norm3", "nullptr", "0", "plain");
    o.comment("6. norm4 -> mlp2 (GELU_tanh), fc2 stores h (no residual).");
    mlp("mlp2", "w.norm4", "nullptr", "0", "plain");
  }
  o.line("}");
  o.line();
  o.comment("The row counts the denoiser calls with are compile-time constants.");
  o.line("void dit_block(const DitCall& c) {");
  o.line("switch (c.rows) {");
  for (int r : s.row_counts) o.line("case " + S(r) + ": return dit_block_rows<" + S(r) + ">(c);");
  o.line("default: break;");
  o.line("}");
  o.line("__builtin_trap();  // the executor never calls with another row count");
  o.line("}");
  o.line();
}

void emit_final(Out& o, const Sizes& s) {
  const int maxrows = s.row_counts.back();
  const int rbD = row_block(maxrows, s.D), rbH = row_block(maxrows, s.H4);
  o.comment("Final layer, two team steps split by output columns:\n"
            " 1. norm_final + adaLN(shift, scale) and proj.0 LayerNorm, both on a " + S(rbD) + "-row\n"
            "    L1 tile -> proj.1 GEMM with bias + GELU_tanh in the epilogue;\n"
            " 2. proj.3 LayerNorm (4D wide) on a " + S(rbH) + "-row tile -> proj.4 GEMM.");
  o.line("template <int kRows>");
  o.line("void final_layer_rows(const FinalCall& c) {");
  o.line("const rt::FinalLayer& w = *c.w;");
  o.line("Epilogue act;");
  o.line("act.act = Act::gelu_tanh;");
  o.line("Epilogue plain;");
  o.line("c.team->split(kH4, kAlign, long(kRows) * kD * kH4, [&](int n0, int n1, int) {");
  o.line("alignas(64) float tile[" + S(rbD) + " * kD];");
  o.line("for (int r0 = 0; r0 < kRows; r0 += " + S(rbD) + ") {");
  o.line("const int r1 = std::min(kRows, r0 + " + S(rbD) + ");");
  o.line("norm_rows(r0, r1, c.h, kD, kD, w.norm_final, c.table, 2 * kD, 0, c.rowt, tile);");
  o.line("kernels::layernorm(r1 - r0, kD, tile, kD, w.proj0.w, w.proj0.b, kEps, nullptr, nullptr, 0, tile, kD);");
  o.line("kernels::gemm(r1 - r0, tile, kD, w.proj1.p, act, c.hidden + std::size_t(r0) * kH4, kH4, n0, n1);");
  o.line("}");
  o.line("});");
  o.line("c.team->split(kTokenDim, kAlign, long(kRows) * kH4 * kTokenDim, [&](int n0, int n1, int) {");
  o.line("alignas(64) float tile[" + S(rbH) + " * kH4];");
  o.line("for (int r0 = 0; r0 < kRows; r0 += " + S(rbH) + ") {");
  o.line("const int r1 = std::min(kRows, r0 + " + S(rbH) + ");");
  o.line("kernels::layernorm(r1 - r0, kH4, c.hidden + std::size_t(r0) * kH4, kH4, w.proj3.w, w.proj3.b, kEps, nullptr,");
  o.line("                   nullptr, 0, tile, kH4);");
  o.line("kernels::gemm(r1 - r0, tile, kH4, w.proj4.p, plain, c.out + std::size_t(r0) * kTokenDim, kTokenDim, n0, n1);");
  o.line("}");
  o.line("});");
  o.line("}");
  o.line();
  o.line("void final_layer(const FinalCall& c) {");
  o.line("switch (c.rows) {");
  for (int r : s.row_counts) o.line("case " + S(r) + ": return final_layer_rows<" + S(r) + ">(c);");
  o.line("default: break;");
  o.line("}");
  o.line("__builtin_trap();  // the executor never calls with another row count");
  o.line("}");
  o.line();
}

void emit_mixer(Out& o, const Sizes& s) {
  o.comment("Token half of a MixerBlock on one item x [kT][kC], on the calling thread:\n"
            "x += W2 . gelu(W1 . norm1(x) + b1) + b2 with row biases. norm1 (over the\n"
            "channels) feeds the right operand of W1, so it is needed whole (z); fc1\n"
            "adds its row bias and applies GELU in the GEMM epilogue, fc2 adds its row\n"
            "bias and accumulates into x there.");
  o.line("template <int kT, int kC, int kHid>");
  o.line("void mixer_tokens_shape(const MixerItemCall& c) {");
  o.line("const rt::Mixer& w = *c.w;");
  o.line("const rt::TokenMlp& t = w.tokens;");
  o.line("kernels::layernorm(kT, kC, c.x, kC, w.norm1.w, w.norm1.b, kEps, nullptr, nullptr, 0, c.z, kC);");
  o.line("const kernels::PackedLinear zb{c.z, nullptr, kT, kC, kC};");
  o.line("Epilogue up;");
  o.line("up.act = Act::gelu_erf;");
  o.line("up.row_bias = t.b1;");
  o.line("kernels::gemm(kHid, t.w1, kT, zb, up, c.hid, kC, 0, kC);");
  o.line("const kernels::PackedLinear hb{c.hid, nullptr, kHid, kC, kC};");
  o.line("Epilogue acc;");
  o.line("acc.accumulate = true;");
  o.line("acc.row_bias = t.b2;");
  o.line("kernels::gemm(kT, t.w2, kHid, hb, acc, c.x, kC, 0, kC);");
  o.line("}");
  o.line();
  o.comment("The mixer shapes of this model's graph.");
  o.line("void mixer_tokens(const MixerItemCall& c) {");
  o.line("const rt::Mixer& w = *c.w;");
  for (const auto& m : s.mixers)
    o.line("if (w.n_tokens == " + S(m.tokens) + " && w.n_channels == " + S(m.channels) + " && w.tokens.hidden == " +
           S(m.hidden) + ") return mixer_tokens_shape<" + S(m.tokens) + ", " + S(m.channels) + ", " + S(m.hidden) +
           ">(c);");
  o.line("__builtin_trap();  // every mixer of the graph is listed above");
  o.line("}");
  o.line();
}

void emit_fusion(Out& o, const Sizes& s) {
  // Rows of one tile of the MLP step: the widest GEMM register tile (12 rows)
  // so the row split and the tiles keep whole register tiles.
  const int rb = row_block(s.Nc, s.D);
  o.comment("Encoder fusion block (DP's SelfAttentionBlock) on x [kNc][kD], kNc = " + S(s.Nc) + " tokens:\n"
            "x += out_proj(attn(norm1(x) Wq, x Wk, x Wv, key_mask)); x += mlp(norm2(x)).\n"
            "Two team steps (one barrier between them):\n"
            " 1. split by heads: norm1 on " + S(rb) + "-row L1 tiles -> the Q columns of this\n"
            "    thread's heads; the K and V columns of those heads from the\n"
            "    un-normalised x; then the masked self-attention of those heads;\n"
            " 2. split by rows (whole " + S(rb) + "-row tiles): out_proj of this thread's rows\n"
            "    with x += (.) in the epilogue; norm2 of those rows on " + S(rb) + "-row L1 tiles ->\n"
            "    fc1 with bias + GELU (erf) in the epilogue; fc2 of the rows with\n"
            "    x += (.) in the epilogue. A row's MLP needs only that row, so there is\n"
            "    no barrier between out_proj and the MLP; each weight matrix is\n"
            "    streamed over all of the thread's rows while it is in L2.\n"
            "Every reduction is inside one kernel call over one row or one output,\n"
            "so 1 and 2 threads (and the generic path) give the same bits.");
  o.line("void fusion_block(const FusionCall& c) {");
  o.line("if (c.tokens != kNc) __builtin_trap();  // the encoder always runs kNc tokens");
  o.line("fusion_block_calls.fetch_add(1, std::memory_order_relaxed);");
  o.line("const rt::FusionBlock& w = *c.w;");
  o.line("Team& team = *c.team;");
  o.line("float* const x = c.x;");
  o.line("Epilogue plain;");
  o.line("Epilogue acc;");
  o.line("acc.accumulate = true;");
  o.line("Epilogue act;");
  o.line("act.act = Act::gelu_erf;");
  o.line("constexpr long kProj = long(kNc) * kD * kD;");
  o.line();
  o.comment("1. norm1 -> Q, x -> K, V (this thread's heads) -> masked self-attention.");
  o.line("team.split(kHeads, 1, 3 * kProj + 2L * kNc * kNc * kD, [&](int h0, int h1, int th) {");
  o.line("alignas(64) float tile[" + S(rb) + " * kD];");
  o.line("for (int r0 = 0; r0 < kNc; r0 += " + S(rb) + ") {");
  o.line("const int r1 = std::min(kNc, r0 + " + S(rb) + ");");
  o.line("const float* xr = x + std::size_t(r0) * kD;");
  o.line("float* qr = c.qkv + std::size_t(r0) * 3 * kD;");
  o.line("kernels::layernorm(r1 - r0, kD, xr, kD, w.norm1.w, w.norm1.b, kEps, nullptr, nullptr, 0, tile, kD);");
  o.line("kernels::gemm(r1 - r0, tile, kD, w.attn.in.p, plain, qr, 3 * kD, h0 * kDh, h1 * kDh);");
  o.line("kernels::gemm(r1 - r0, xr, kD, w.attn.in.p, plain, qr, 3 * kD, kD + h0 * kDh, kD + h1 * kDh);");
  o.line("kernels::gemm(r1 - r0, xr, kD, w.attn.in.p, plain, qr, 3 * kD, 2 * kD + h0 * kDh, 2 * kD + h1 * kDh);");
  o.line("}");
  o.line("for (int hd = h0; hd < h1; ++hd)");
  o.line("  kernels::attention(kNc, kNc, kHeads, kDh, kScale, c.qkv, 3 * kD, c.qkv + kD, 3 * kD, c.qkv + 2 * kD, 3 * kD,");
  o.line("                     c.key_mask, c.o, kD, hd, hd + 1, c.attn_scratch[th]);");
  o.line("});");
  o.comment("2. by rows: out_proj + residual, norm2 -> fc1 + GELU (erf) -> fc2 + residual.");
  o.line("team.split(kNc, " + S(rb) + ", 9 * kProj, [&](int b, int e, int) {");
  o.line("float* const xb = x + std::size_t(b) * kD;");
  o.line("float* const hb = c.hidden + std::size_t(b) * kH4;");
  o.line("kernels::gemm(e - b, c.o + std::size_t(b) * kD, kD, w.attn.out.p, acc, xb, kD, 0, kD);");
  o.line("alignas(64) float tile[" + S(rb) + " * kD];");
  o.line("for (int r0 = b; r0 < e; r0 += " + S(rb) + ") {");
  o.line("const int m = std::min(e, r0 + " + S(rb) + ") - r0;");
  o.line("kernels::layernorm(m, kD, x + std::size_t(r0) * kD, kD, w.norm2.w, w.norm2.b, kEps, nullptr, nullptr, 0, tile,");
  o.line("                   kD);");
  o.line("kernels::gemm(m, tile, kD, w.mlp.fc1.p, act, c.hidden + std::size_t(r0) * kH4, kH4, 0, kH4);");
  o.line("}");
  o.line("kernels::gemm(e - b, hb, kH4, w.mlp.fc2.p, acc, xb, kD, 0, kD);");
  o.line("});");
  o.line("}");
  o.line();
}

std::string generate_set(const Sizes& s, int index) {
  Out o;
  emit_header(o, s, index);
  emit_dit(o, s);
  emit_final(o, s);
  emit_mixer(o, s);
  emit_fusion(o, s);
  o.line("}  // namespace");
  o.line();
  o.line("extern const KernelSet kSet = {\"" + s.sig + "\", \"" + kGenerator +
         "\", dit_block, final_layer, mixer_tokens, fusion_block};");
  o.line();
  o.line("}  // namespace dfp::gen::set" + S(index));
  return o.str();
}

void write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  if (!f) throw dfp::Error(path + ": cannot write");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::string dir;
    std::vector<std::string> models;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--help" || a == "-h") {
        std::cout << kUsage;
        return 0;
      }
      if (a == "-o") {
        if (++i == argc) throw dfp::Error("-o needs a directory");
        dir = argv[i];
      } else {
        models.push_back(a);
      }
    }
    if (dir.empty() || models.empty()) {
      std::cerr << kUsage;
      return 2;
    }
    std::ostringstream inc, list;
    std::set<std::string> seen;
    inc << "// generated by dfp-codegen, do not edit.\n"
        << "// Generator: " << kGenerator << "\n"
        << "// The generated kernel sets of this build: DFP_GEN_KERNEL_SET(index, \"signature\").\n"
        << "// Included by the registry, the tests and the benchmarks with their own\n"
        << "// definition of DFP_GEN_KERNEL_SET.\n";
    for (std::size_t i = 0; i < models.size(); ++i) {
      const Sizes s = sizes_of(config_of(models[i]));
      const int idx = int(i);
      const bool dup = !seen.insert(s.sig).second;
      if (dup) {
        write(dir + "/gen_set_" + S(idx) + ".cpp", "// generated by dfp-codegen, do not edit.\n// " + s.sig +
                                                        ": already generated by an earlier model of the list.\n");
      } else {
        write(dir + "/gen_set_" + S(idx) + ".cpp", generate_set(s, idx));
        inc << "DFP_GEN_KERNEL_SET(" << idx << ", \"" << s.sig << "\")\n";
      }
      std::cout << "dfp-codegen: " << s.sig << (dup ? " (duplicate, skipped)" : "") << " -> gen_set_" << idx
                << ".cpp\n";
    }
    write(dir + "/kernel_sets.inc", inc.str());
    Out r;
    r.comment("generated by dfp-codegen, do not edit.\n"
              "Generator: " + std::string(kGenerator) + "\n"
              "The registry of generated kernel sets (runtime/generated.cpp reads it),\n"
              "from kernel_sets.inc.");
    r.line("#include \"runtime/generated.h\"");
    r.line();
    r.line("#define DFP_GEN_KERNEL_SET(i, sig) \\");
    r.line("  namespace dfp::gen::set##i {      \\");
    r.line("  extern const KernelSet kSet;      \\");
    r.line("  }");
    r.line("#include \"kernel_sets.inc\"");
    r.line("#undef DFP_GEN_KERNEL_SET");
    r.line();
    r.line("namespace dfp::gen::detail {");
    r.line("#define DFP_GEN_KERNEL_SET(i, sig) &dfp::gen::set##i::kSet,");
    r.line("extern const KernelSet* const kSets[] = {");
    r.line("#include \"kernel_sets.inc\"");
    r.line("    nullptr};");
    r.line("#undef DFP_GEN_KERNEL_SET");
    r.line("extern const int kSetCount = int(sizeof(kSets) / sizeof(kSets[0])) - 1;");
    r.line("}  // namespace dfp::gen::detail");
    write(dir + "/registry.cpp", r.str());
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "dfp-codegen: " << e.what() << "\n";
    return 1;
  }
}
