// Generated (codegen/dfp-codegen) vs generic kernels at the default DFP and
// DP sizes: one DiT block, one final layer, one mixer token-MLP item, one
// encoder fusion block, one denoiser call and one encoder pass, on 1 and 2
// threads.
//
//   bench_codegen --benchmark_min_time=0.5 --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
//
// The generic block is the executor's own op sequence (runtime/executor.cpp
// denoise_dfp, Session::linear's split rules), reproduced here because the
// Session runs it only inside a whole denoiser call.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "bench/common/denoiser_call.h"
#include "model/format.h"
#include "runtime/executor.h"
#include "runtime/generated.h"
#include "runtime/model_access.h"
#include "model/model_file.h"
#include "runtime/planner.h"
#include "runtime/scene.h"
#include "runtime/team.h"

using namespace dfp;

namespace {

constexpr const char* kGeneratedSets[] = {
#define DFP_GEN_KERNEL_SET(i, sig) sig,
#include "kernel_sets.inc"
#undef DFP_GEN_KERNEL_SET
};

std::shared_ptr<const Model> model_of(Arch arch) {
  static std::shared_ptr<const Model> m[2];
  auto& p = m[arch == Arch::dp];
  if (!p) {
    Config c;
    c.arch = arch;
    if (arch == Arch::dfp) c.predicted_neighbor_num = 0;
    set_default_normalizers(c);
    auto bytes = build_model_file(c, random_weights(c, 1), "bench_codegen");
    p = Model::from_bytes(bytes.data(), bytes.size(), "random");
  }
  return p;
}

std::vector<float> randn(std::size_t n, float s, unsigned seed) {
  std::mt19937 g(seed);
  std::normal_distribution<float> d(0.0f, s);
  std::vector<float> v(n);
  for (auto& x : v) x = d(g);
  return v;
}

// The generic path's op wrappers, as runtime/executor.cpp has them.
void linear(Team& t, int m, const float* x, int ldx, const rt::Lin& w, const kernels::Epilogue& e, float* y, int ldy) {
  const long work = long(m) * w.p.n * w.p.k;
  t.split(w.p.n, kernels::kPackAlign, work,
          [&](int b, int en, int) { kernels::gemm(m, x, ldx, w.p, e, y, ldy, b, en); });
}
void ln_mod(int m, int D, const float* h, const rt::Norm& w, const float* tab, int ld, int shift, const int* rowt,
            float* out) {
  for (int r0 = 0; r0 < m;) {
    int r1 = r0 + 1;
    while (r1 < m && rowt[r1] == rowt[r0]) ++r1;
    const float* row = tab + std::size_t(rowt[r0]) * ld;
    kernels::layernorm(r1 - r0, D, h + std::size_t(r0) * D, D, w.w, w.b, 1e-5f, row + shift, row + shift + D, 0,
                       out + std::size_t(r0) * D, D);
    r0 = r1;
  }
}
void attention(Team& t, float* const* scratch, int heads, int dh, int groups, int lq, int lk, const float* q, int ldq,
               const float* k, int ldk, const float* v, int ldv, float* o, int ldo, bool shared) {
  const float scale = float(1.0 / std::sqrt(double(dh)));
  t.split(groups * heads, 1, long(groups) * heads * lq * lk * dh * 2, [&](int b, int e, int th) {
    for (int wi = b; wi < e; ++wi) {
      const int g = wi / heads, h = wi % heads;
      const std::size_t ko = shared ? 0 : std::size_t(g) * lk;
      kernels::attention(lq, lk, heads, dh, scale, q + std::size_t(g) * lq * ldq, ldq, k + ko * ldk, ldk, v + ko * ldv,
                         ldv, nullptr, o + std::size_t(g) * lq * ldo, ldo, h, h + 1, scratch[th]);
    }
  });
}
kernels::Epilogue gated(const float* g, int ldg) {
  kernels::Epilogue e;
  e.gate = g, e.ldg = ldg, e.accumulate = true;
  return e;
}

// The generic DFP DiT block (runtime/executor.cpp, denoise_dfp's loop body).
void generic_dfp_block(const gen::DitCall& c, const Config& cfg) {
  Team& t = *c.team;
  const rt::DitBlock& w = *c.w;
  const int D = cfg.hidden_dim, M = c.rows, N = c.tokens, A = c.table_ld, H = cfg.num_heads, dh = D / H;
  ln_mod(M, D, c.h, w.norm1, c.table, A, 0, c.rowt, c.a);
  linear(t, M, c.a, D, w.attn.in, {}, c.qkv, 3 * D);
  attention(t, c.attn_scratch, H, dh, c.branches, N, N, c.qkv, 3 * D, c.qkv + D, 3 * D, c.qkv + 2 * D, 3 * D, c.o, D,
            false);
  linear(t, M, c.o, D, w.attn.out, gated(c.gates, 3 * D), c.h, D);
  ln_mod(M, D, c.h, w.norm2, c.table, A, 3 * D, c.rowt, c.a);
  t.split(D, kernels::kPackAlign, long(M) * D * D,
          [&](int b, int e, int) { kernels::gemm(M, c.a, D, w.cross.in.p, {}, c.q, D, b, e); });
  t.split(H, 1, long(H) * M * c.context * dh * 2, [&](int h0, int h1, int th) {
    kernels::attention_kt(M, c.context, dh, float(1.0 / std::sqrt(double(dh))), c.q, D, c.kt, c.ldkt, c.kv + 2 * D,
                          3 * D, c.o, D, h0, h1, c.attn_scratch[th]);
  });
  linear(t, M, c.o, D, w.cross.out, gated(c.gates + D, 3 * D), c.h, D);
  ln_mod(M, D, c.h, w.norm3, c.table, A, 6 * D, c.rowt, c.a);
  kernels::Epilogue e1;
  e1.act = kernels::Act::gelu_tanh;
  linear(t, M, c.a, D, w.mlp.fc1, e1, c.hidden, 4 * D);
  linear(t, M, c.hidden, 4 * D, w.mlp.fc2, gated(c.gates + 2 * D, 3 * D), c.h, D);
}

// The generic final layer (Session::final_layer).
void generic_final(const gen::FinalCall& c, const Config& cfg) {
  Team& t = *c.team;
  const rt::FinalLayer& f = *c.w;
  const int D = cfg.hidden_dim, m = c.rows;
  ln_mod(m, D, c.h, f.norm_final, c.table, 2 * D, 0, c.rowt, c.a);
  kernels::layernorm(m, D, c.a, D, f.proj0.w, f.proj0.b, 1e-5f, nullptr, nullptr, 0, c.a, D);
  kernels::Epilogue gt;
  gt.act = kernels::Act::gelu_tanh;
  linear(t, m, c.a, D, f.proj1, gt, c.hidden, 4 * D);
  kernels::layernorm(m, 4 * D, c.hidden, 4 * D, f.proj3.w, f.proj3.b, 1e-5f, nullptr, nullptr, 0, c.hidden, 4 * D);
  linear(t, m, c.hidden, 4 * D, f.proj4, {}, c.out, cfg.token_dim());
}

// The generic mixer token half (Session::mixer_item + token_mlp).
void generic_mixer(const gen::MixerItemCall& c) {
  const rt::Mixer& w = *c.w;
  const rt::TokenMlp& t = w.tokens;
  const int T = w.n_tokens, C = w.n_channels;
  kernels::layernorm(T, C, c.x, C, w.norm1.w, w.norm1.b, 1e-5f, nullptr, nullptr, 0, c.z, C);
  kernels::PackedLinear zb{c.z, nullptr, t.in, C, C};
  kernels::Epilogue up;
  up.act = kernels::Act::gelu_erf;
  up.row_bias = t.b1;
  kernels::gemm(t.hidden, t.w1, t.in, zb, up, c.hid, C, 0, C);
  kernels::PackedLinear hb{c.hid, nullptr, t.hidden, C, C};
  kernels::Epilogue acc;
  acc.accumulate = true;
  acc.row_bias = t.b2;
  kernels::gemm(t.out, t.w2, t.hidden, hb, acc, c.x, C, 0, C);
}

// The generic encoder fusion block (Session::run_encoder's loop body, with
// Session::linear's split rule: rows when m >= 32 x threads, else columns;
// Session::layernorm by rows; Session::attention by heads).
void enc_linear(Team& t, int m, const float* x, int ldx, const rt::Lin& w, const kernels::Epilogue& e, float* y,
                int ldy, int n0, int n1) {
  const long work = long(m) * (n1 - n0) * w.p.k;
  if (m >= 32 * t.size()) {
    t.split(m, 8, work, [&](int b, int en, int) {
      kernels::gemm(en - b, x + std::size_t(b) * ldx, ldx, w.p, e, y + std::size_t(b) * ldy, ldy, n0, n1);
    });
  } else {
    t.split(n1 - n0, kernels::kPackAlign, work,
            [&](int b, int en, int) { kernels::gemm(m, x, ldx, w.p, e, y, ldy, n0 + b, n0 + en); });
  }
}
void enc_layernorm(Team& t, int m, const float* x, const rt::Norm& w, float* y) {
  t.split(m, 1, long(m) * w.n * 4, [&](int b, int e, int) {
    kernels::layernorm(e - b, w.n, x + std::size_t(b) * w.n, w.n, w.w, w.b, 1e-5f, nullptr, nullptr, 0,
                       y + std::size_t(b) * w.n, w.n);
  });
}
void generic_fusion(const gen::FusionCall& c, const Config& cfg) {
  Team& t = *c.team;
  const rt::FusionBlock& w = *c.w;
  const int D = cfg.hidden_dim, Nc = c.tokens, H = cfg.num_heads, dh = D / H;
  const float scale = float(1.0 / std::sqrt(double(dh)));
  kernels::Epilogue acc;
  acc.accumulate = true;
  enc_layernorm(t, Nc, c.x, w.norm1, c.z);
  enc_linear(t, Nc, c.z, D, w.attn.in, {}, c.qkv, 3 * D, 0, D);
  enc_linear(t, Nc, c.x, D, w.attn.in, {}, c.qkv, 3 * D, D, 3 * D);
  t.split(H, 1, long(H) * Nc * Nc * dh * 2, [&](int b, int e, int th) {
    for (int h = b; h < e; ++h)
      kernels::attention(Nc, Nc, H, dh, scale, c.qkv, 3 * D, c.qkv + D, 3 * D, c.qkv + 2 * D, 3 * D, c.key_mask, c.o,
                         D, h, h + 1, c.attn_scratch[th]);
  });
  enc_linear(t, Nc, c.o, D, w.attn.out, acc, c.x, D, 0, D);
  enc_layernorm(t, Nc, c.x, w.norm2, c.z);
  kernels::Epilogue e1;
  e1.act = w.mlp.act;
  enc_linear(t, Nc, c.z, D, w.mlp.fc1, e1, c.hidden, 4 * D, 0, 4 * D);
  enc_linear(t, Nc, c.hidden, 4 * D, w.mlp.fc2, acc, c.x, D, 0, D);
}

struct BlockBufs {
  std::vector<float> h, table, kv, kt, gates, a, qkv, q, o, hid, out;
  std::vector<int> rowt;
  std::vector<AlignedFloats> sc;
  std::vector<float*> scp;
  BlockBufs(const Config& c, int rows, int threads) {
    const int D = c.hidden_dim, A = 9 * D, Nc = c.context_tokens();
    h = randn(std::size_t(rows) * D, 1, 1), table = randn(4 * std::size_t(A), 0.3f, 2);
    kv = randn(std::size_t(Nc) * 3 * D, 1, 3), gates = randn(std::size_t(rows) * 3 * D, 0.3f, 4);
    kt.assign(std::size_t(D) * kernels::packed_ld(Nc), 0.0f);
    kernels::transpose(Nc, D, kv.data() + D, 3 * D, kt.data(), kernels::packed_ld(Nc));
    a.resize(std::size_t(rows) * D), qkv.resize(std::size_t(rows) * 3 * D), q.resize(std::size_t(rows) * 3 * D);
    o.resize(std::size_t(rows) * D), hid.resize(std::size_t(rows) * 4 * D), out.resize(std::size_t(rows) * c.token_dim());
    rowt.resize(std::size_t(rows));
    for (int r = 0; r < rows; ++r) rowt[std::size_t(r)] = std::min(3, r % c.dfp_tokens());
    for (int i = 0; i < threads; ++i) sc.emplace_back(std::size_t(std::max(Nc, rows * kernels::packed_ld(Nc))) + 16);
    for (auto& s : sc) scp.push_back(s.data());
  }
};

const gen::KernelSet& set_of(const Config& c) {
  const gen::KernelSet* k = gen::find(c.signature());
  if (!k) throw std::runtime_error("no generated kernels for " + c.signature());
  return *k;
}

// args: generated (0/1), threads
void BM_dit_block(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  const Config& c = m->config();
  const bool gen = st.range(0) != 0;
  Team team(int(st.range(1)), {});
  const int rows = 2 * c.dfp_tokens();
  BlockBufs b(c, rows, team.size());
  const std::vector<float> h0 = b.h;
  gen::DitCall call{&model_weights(*m).dit[0], 2, c.dfp_tokens(), rows, b.h.data(), b.table.data(), 9 * c.hidden_dim,
                    b.rowt.data(), b.kv.data(), c.context_tokens(), b.kt.data(), kernels::packed_ld(c.context_tokens()),
                    nullptr, b.a.data(), b.qkv.data(), b.q.data(),
                    b.o.data(), b.hid.data(), b.gates.data(), b.scp.data(), &team};
  const gen::KernelSet& k = set_of(c);
  for (auto _ : st) {
    std::memcpy(b.h.data(), h0.data(), h0.size() * sizeof(float));  // h stays bounded
    if (gen) k.dit_block(call);
    else generic_dfp_block(call, c);
    benchmark::DoNotOptimize(b.h.data());
  }
  st.SetLabel(gen ? "generated" : "generic");
}

void BM_final_layer(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  const Config& c = m->config();
  const bool gen = st.range(0) != 0;
  Team team(int(st.range(1)), {});
  const int rows = 2 * c.dfp_tokens();
  BlockBufs b(c, rows, team.size());
  gen::FinalCall call{&model_weights(*m).final_layer, rows, b.h.data(), b.table.data(), b.rowt.data(), b.a.data(),
                      b.hid.data(), b.out.data(), &team};
  const gen::KernelSet& k = set_of(c);
  for (auto _ : st) {
    if (gen) k.final_layer(call);
    else generic_final(call, c);
    benchmark::DoNotOptimize(b.out.data());
  }
  st.SetLabel(gen ? "generated" : "generic");
}

void BM_mixer_tokens(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  const bool gen = st.range(0) != 0;
  const rt::Mixer& w = model_weights(*m).agents.blocks[0];
  std::vector<float> x0 = randn(std::size_t(w.n_tokens) * w.n_channels, 1, 5), x = x0, z(x.size()), hid(x.size());
  const gen::KernelSet& k = set_of(m->config());
  gen::MixerItemCall call{&w, x.data(), z.data(), hid.data()};
  for (auto _ : st) {
    std::memcpy(x.data(), x0.data(), x0.size() * sizeof(float));
    if (gen) k.mixer_tokens(call);
    else generic_mixer(call);
    benchmark::DoNotOptimize(x.data());
  }
  st.SetLabel(gen ? "generated" : "generic");
}

// One encoder fusion block on Nc = agents + statics + lanes tokens (DFP
// default: 32 + 5 + 70), some keys masked as a real scene masks them.
void BM_fusion_block(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  const Config& c = m->config();
  const bool gen = st.range(0) != 0;
  Team team(int(st.range(1)), {});
  const int D = c.hidden_dim, Nc = c.context_tokens();
  const std::vector<float> x0 = randn(std::size_t(Nc) * D, 1, 6);
  std::vector<float> x = x0;
  AlignedFloats z(std::size_t(Nc) * D), qkv(std::size_t(Nc) * 3 * D), o(std::size_t(Nc) * D),
      hid(std::size_t(Nc) * 4 * D);
  std::vector<std::uint8_t> mask(std::size_t(Nc), 0);
  for (int j = 1; j < Nc; ++j) mask[std::size_t(j)] = std::uint8_t(j % 5 == 4);
  std::vector<AlignedFloats> sc;
  std::vector<float*> scp;
  for (int i = 0; i < team.size(); ++i) sc.emplace_back(std::size_t(Nc) + 16);
  for (auto& s : sc) scp.push_back(s.data());
  gen::FusionCall call{&model_weights(*m).fusion[0], Nc, x.data(), mask.data(), z.data(), qkv.data(), o.data(), hid.data(),
                       scp.data(), &team};
  const gen::KernelSet& k = set_of(c);
  if (!k.fusion_block) throw std::runtime_error("no generated fusion block for " + c.signature());
  for (auto _ : st) {
    std::memcpy(x.data(), x0.data(), x0.size() * sizeof(float));  // x stays bounded
    if (gen) k.fusion_block(call);
    else generic_fusion(call, c);
    benchmark::DoNotOptimize(x.data());
  }
  st.SetLabel(gen ? "generated" : "generic");
}

PlannerOptions opts(bool gen, int threads) {
  PlannerOptions o;
  o.kernels = gen ? KernelPath::generated : KernelPath::generic;
  o.threads = threads;
  return o;
}

// One denoiser call (median of a plan's calls, as bench/runtime does):
// args generated, threads, arch (0 dfp, 1 dp).
void BM_denoiser_call(benchmark::State& st) {
  auto m = model_of(st.range(2) ? Arch::dp : Arch::dfp);
  Planner p(m, opts(st.range(0) != 0, int(st.range(1))));
  dfp::bench::time_denoiser_calls(st, p, Scene::worst_case(m->config(), 1));
  st.SetLabel(std::string(p.kernel_path()) + (st.range(2) ? " dp" : " dfp"));
}

// The encoder (its mixers take the generated token-MLP item).
void BM_encoder(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  Planner p(m, opts(st.range(0) != 0, int(st.range(1))));
  const Scene s = Scene::worst_case(m->config(), 1);
  for (auto _ : st) p.encode(s, {});
  st.SetLabel(p.kernel_path());
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::AddCustomContext("isa", kernels::isa_name(kernels::active_isa()));
  std::string sets;
  for (const char* s : kGeneratedSets) sets += std::string(sets.empty() ? "" : " ") + s;
  benchmark::AddCustomContext("generated_sets", sets);
  for (int threads : {1, 2})
    for (int gen : {0, 1}) {
      benchmark::RegisterBenchmark("dit_block/dfp_default", BM_dit_block)->Args({gen, threads})->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark("final_layer/dfp_default", BM_final_layer)->Args({gen, threads})->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark("fusion_block/dfp_default", BM_fusion_block)->Args({gen, threads})->Unit(benchmark::kMicrosecond);
      if (threads == 1)
        benchmark::RegisterBenchmark("mixer_tokens/64x128", BM_mixer_tokens)->Args({gen, 1})->Unit(benchmark::kMicrosecond);
      for (int arch : {0, 1})
        benchmark::RegisterBenchmark("denoiser_call", BM_denoiser_call)
            ->Args({gen, threads, arch})
            ->UseManualTime()
            ->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark("encoder/worst_case", BM_encoder)->Args({gen, threads})->Unit(benchmark::kMillisecond);
    }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
