#include "runtime/executor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <mutex>

#include "model/io/error.h"
#include "model/model_file.h"
#include "runtime/generated.h"
#include "runtime/log.h"
#include "runtime/model_access.h"
#include "runtime/schedule.h"

namespace dfp {

// ---------------------------------------------------------------------------
// Storage

AlignedFloats::AlignedFloats(std::size_t n) : n_(n) {
  const std::size_t bytes = (n * sizeof(float) + 63) / 64 * 64;
  p_ = static_cast<float*>(std::aligned_alloc(64, bytes ? bytes : 64));
  if (!p_) throw Error("out of memory: " + std::to_string(bytes) + " bytes");
  std::memset(p_, 0, bytes);
}
AlignedFloats& AlignedFloats::operator=(AlignedFloats&& o) noexcept {
  if (this != &o) {
    std::free(p_);
    p_ = o.p_, n_ = o.n_;
    o.p_ = nullptr, o.n_ = 0;
  }
  return *this;
}
AlignedFloats::~AlignedFloats() { std::free(p_); }

// ---------------------------------------------------------------------------
// Binding the weights: walk the graph, pack every Linear.

namespace {

using kernels::Act;
using kernels::Epilogue;

struct Binder {
  const ModelFile& f;
  BoundWeights& w;

  const float* t(const std::string& name) { return f.tensor(name); }
  rt::Norm norm(const std::string& p) {
    const auto& info = f.tensor_info(p + "weight");
    return {info.data, t(p + "bias"), int(info.shape[0])};
  }
  rt::Lin lin(const std::string& p, const char* weight = "weight", const char* bias = "bias") {
    const auto& info = f.tensor_info(p + weight);
    const int n = int(info.shape[0]), k = int(info.shape[1]);
    AlignedFloats buf(kernels::packed_size(n, k));
    kernels::pack_linear(info.data, n, k, buf.data());
    rt::Lin l;
    l.p = kernels::panels(buf.data(), t(p + bias), k, n);
    w.packed.push_back(std::move(buf));
    return l;
  }
  rt::Mlp mlp(const std::string& p, Act act) { return {lin(p + "fc1."), lin(p + "fc2."), act}; }
  rt::TokenMlp token_mlp(const std::string& p) {
    const auto& w1 = f.tensor_info(p + "fc1.weight");
    const auto& w2 = f.tensor_info(p + "fc2.weight");
    return {w1.data, t(p + "fc1.bias"), w2.data, t(p + "fc2.bias"), int(w1.shape[1]), int(w1.shape[0]),
            int(w2.shape[0])};
  }
  rt::Mha mha(const std::string& p) { return {lin(p, "in_proj_weight", "in_proj_bias"), lin(p + "out_proj.")}; }
  rt::Mixer mixer(const BlockDesc& b) {
    return {norm(b.prefix + "norm1."), norm(b.prefix + "norm2."), token_mlp(b.prefix + "tokens_mlp."),
            mlp(b.prefix + "channels_mlp.", Act::gelu_erf), b.tokens, b.width};
  }
};

Act act_of(Activation a) {
  switch (a) {
    case Activation::gelu: return Act::gelu_erf;
    case Activation::gelu_tanh: return Act::gelu_tanh;
    case Activation::silu: return Act::silu;
    default: return Act::none;
  }
}

bool ends_with(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

}  // namespace

std::unique_ptr<BoundWeights> BoundWeights::bind(const ModelFile& f) {
  auto w = std::make_unique<BoundWeights>();
  Binder b{f, *w};
  for (const BlockDesc& blk : f.graph()) {
    const std::string& n = blk.name;
    rt::MixerEncoder* enc = blk.stage == Stage::agent_encoder ? &w->agents
                            : blk.stage == Stage::lane_encoder ? &w->lanes
                                                               : nullptr;
    switch (blk.stage) {
      case Stage::agent_encoder:
      case Stage::lane_encoder:
        if (ends_with(n, ".channel_pre_project")) enc->channel_pre = b.mlp(blk.prefix, act_of(blk.activation));
        else if (ends_with(n, ".token_pre_project")) enc->token_pre = b.token_mlp(blk.prefix);
        else if (blk.kind == BlockKind::mixer) enc->blocks.push_back(b.mixer(blk));
        else if (ends_with(n, ".type_emb")) enc->type_emb = b.lin(blk.prefix);
        else if (ends_with(n, ".speed_limit_emb")) enc->speed_emb = b.lin(blk.prefix);
        else if (ends_with(n, ".unknown_speed_emb")) enc->unknown_speed = b.t(blk.prefix + "weight");
        else if (ends_with(n, ".traffic_emb")) enc->traffic_emb = b.lin(blk.prefix);
        else if (ends_with(n, ".norm")) enc->norm = b.norm(blk.prefix);
        else if (ends_with(n, ".emb_project")) enc->emb_project = b.mlp(blk.prefix, act_of(blk.activation));
        else throw Error(f.name() + ": graph block '" + n + "' has no binding");
        break;
      case Stage::static_encoder: w->statics = b.mlp(blk.prefix, act_of(blk.activation)); break;
      case Stage::fusion:
        if (blk.kind == BlockKind::linear) w->pos_emb = b.lin(blk.prefix);
        else if (blk.kind == BlockKind::layer_norm) w->fusion_norm = b.norm(blk.prefix);
        else
          w->fusion.push_back({b.norm(blk.prefix + "norm1."), b.norm(blk.prefix + "norm2."), b.mha(blk.prefix + "attn."),
                               b.mlp(blk.prefix + "mlp.", Act::gelu_erf)});
        break;
      case Stage::route_encoder:
        if (ends_with(n, ".channel_pre_project")) w->route_channel_pre = b.mlp(blk.prefix, Act::gelu_erf);
        else if (ends_with(n, ".token_pre_project")) w->route_token_pre = b.token_mlp(blk.prefix);
        else if (blk.kind == BlockKind::mixer) w->route_mixer = b.mixer(blk);
        else if (blk.kind == BlockKind::layer_norm) w->route_norm = b.norm(blk.prefix);
        else w->route_emb = b.mlp(blk.prefix, Act::gelu_erf);
        break;
      case Stage::time_embedding:
        w->t_mlp0 = b.lin(blk.prefix + "mlp.0.");
        w->t_mlp2 = b.lin(blk.prefix + "mlp.2.");
        break;
      case Stage::denoiser:
        if (blk.kind == BlockKind::mlp) {
          w->preproj = b.mlp(blk.prefix, Act::gelu_erf);
        } else if (blk.kind == BlockKind::embedding) {
          w->token_embedding = b.t(blk.prefix + "weight");
        } else if (blk.kind == BlockKind::final_layer) {
          const std::string& p = blk.prefix;
          w->final_layer = {b.lin(p + "adaLN_modulation.1."), b.norm(p + "norm_final."), b.norm(p + "proj.0."),
                            b.norm(p + "proj.3."), b.lin(p + "proj.1."), b.lin(p + "proj.4.")};
        } else {
          const std::string& p = blk.prefix;
          rt::DitBlock d;
          d.ada = b.lin(p + "adaLN_modulation.1.");
          d.norm1 = b.norm(p + "norm1.");
          d.norm2 = b.norm(p + "norm2.");
          d.norm3 = b.norm(p + "norm3.");
          d.attn = b.mha(p + "attn.");
          d.cross = b.mha(p + "cross_attn.");
          if (blk.kind == BlockKind::dfp_dit) {
            d.mlp = b.mlp(p + "mlp.", Act::gelu_tanh);
          } else {
            d.norm4 = b.norm(p + "norm4.");
            d.mlp = b.mlp(p + "mlp1.", Act::gelu_tanh);
            d.mlp2 = b.mlp(p + "mlp2.", Act::gelu_tanh);
          }
          w->dit.push_back(std::move(d));
        }
        break;
    }
  }
  return w;
}

// ---------------------------------------------------------------------------
// Buffers of one session, sized for the worst case at construction.

struct Session::Buffers {
  // Normalised inputs.
  AlignedFloats ego, ego_past, agents, statics, lanes, speed, has_speed, route;
  // Encoder scratch.
  AlignedFloats feat, s0, s1, s2, s3, pooled, side, emb;
  std::vector<int> index;
  AlignedFloats tokens, pos, pe, z, qkv, attn_o, hidden, C;
  std::vector<std::uint8_t> invalid, mask;
  std::vector<AlignedFloats> kv;  // per decoder block [Nc, 3D]: columns [D, 3D) hold K and V of C
  std::vector<AlignedFloats> kt;  // per decoder block K^T [D][packed_ld(Nc)], zero past column Nc
  AlignedFloats r, route_pts;
  // Denoiser.
  AlignedFloats dx, dout, h, y, sy, tfeat, ttmp, a, dqkv, dq, do_, dhidden, fin;
  AlignedFloats mtab, ftab, gates, px, hp, hcur;  // modulation tables, per-row gates, preproj cache
  std::vector<int> rowt;                          // table row of each denoiser row
  std::vector<double> rtimes;                     // time of each denoiser row
  std::vector<std::uint8_t> dmask;
  std::vector<AlignedFloats> scratch, tz, th;  // per thread
  std::vector<float*> scratch_ptrs;
  // Sampler.
  AlignedFloats state, x0, prev0, prev1, hist, cur, noise_T, noise_u, noise_g, fused, stitched;
  std::vector<double> times;
};

Session::Session(std::shared_ptr<const Model> model, const PlannerOptions& options, const std::vector<int>& cores)
    : model_(std::move(model)), c_(model_->config()), w_(model_weights(*model_)), team_(options.threads, cores, options.spin_us),
      b_(std::make_unique<Buffers>()) {
  recompute_ = options.recompute;
  if (options.kernels != KernelPath::generic) gen_ = gen::find(c_.signature());
  if (options.kernels == KernelPath::generated && !gen_)
    throw Error("planner: no generated kernels for " + c_.signature() +
                " in this build (rebuild with -DDFP_KERNEL_MODELS=<model.dfp>)");
  if (options.kernels == KernelPath::automatic && !gen_) {
    // Said once per signature and process.
    static std::mutex mu;
    static std::vector<std::string> told;
    std::lock_guard<std::mutex> lock(mu);
    if (std::find(told.begin(), told.end(), c_.signature()) == told.end()) {
      told.push_back(c_.signature());
      log_message(LogLevel::info, "no generated kernels for " + c_.signature() + " in this build; running the generic path");
    }
  }
  max_steps_ = options.max_steps > 0 ? options.max_steps : std::max(20, c_.sampler.steps);
  if (max_steps_ > PhaseTimes::kMaxCalls - 1)
    throw Error("planner: max_steps = " + std::to_string(max_steps_) + ", expected 1 .. " +
                std::to_string(PhaseTimes::kMaxCalls - 1));
  const Config& c = c_;
  Buffers& b = *b_;
  const int D = c.hidden_dim, Nc = c.context_tokens(), T = c.time_len;
  const std::size_t A = std::size_t(c.agent_num), Ln = std::size_t(c.lane_num);
  b.ego = AlignedFloats(kEgoFeatures);
  b.ego_past = AlignedFloats(std::size_t(T) * 4);
  b.agents = AlignedFloats(A * T * kAgentFeatures);
  b.statics = AlignedFloats(std::size_t(c.static_objects_num) * kStaticFeatures + 1);
  b.lanes = AlignedFloats(Ln * c.lane_len * kLaneFeatures);
  b.speed = AlignedFloats(Ln);
  b.has_speed = AlignedFloats(Ln);
  b.route = AlignedFloats(std::size_t(c.route_num) * c.route_len * kLaneFeatures);
  // Items of one encoder: agents, lanes or static objects (index, feat, emb).
  const std::size_t items = std::max({A, Ln, std::size_t(c.static_objects_num)});
  const std::size_t steps = std::size_t(std::max({T, c.lane_len, kMixerTokens}));
  const std::size_t rp = std::size_t(c.route_num) * c.route_len;
  const std::size_t s = std::max(items * steps * kMixerChannels, rp * kRouteChannels);
  b.feat = AlignedFloats(items * steps * 9);
  b.s0 = AlignedFloats(s), b.s1 = AlignedFloats(s), b.s2 = AlignedFloats(s), b.s3 = AlignedFloats(s);
  b.pooled = AlignedFloats(items * kMixerChannels);
  b.side = AlignedFloats(items * 4);
  b.emb = AlignedFloats(items * std::max(D, kMixerChannels));
  b.index.resize(items);
  b.tokens = AlignedFloats(std::size_t(Nc) * D);
  b.pos = AlignedFloats(std::size_t(Nc) * 7);
  b.pe = AlignedFloats(std::size_t(Nc) * D);
  b.z = AlignedFloats(std::size_t(Nc) * D);
  b.qkv = AlignedFloats(std::size_t(Nc) * 3 * D);
  b.attn_o = AlignedFloats(std::size_t(Nc) * D);
  b.hidden = AlignedFloats(std::size_t(Nc) * 4 * D);
  b.C = AlignedFloats(std::size_t(Nc) * D);
  b.invalid.resize(std::size_t(Nc));
  b.mask.resize(std::size_t(Nc));
  for (int i = 0; i < c.decoder_depth; ++i) {
    b.kv.emplace_back(std::size_t(Nc) * 3 * D);
    b.kt.emplace_back(std::size_t(D) * kernels::packed_ld(Nc));  // zeroed: the padding columns stay 0
  }
  b.r = AlignedFloats(std::size_t(D));
  b.route_pts = AlignedFloats(rp * 4);

  const std::size_t M = std::size_t(c.arch == Arch::dfp ? 2 * c.dfp_tokens() : c.dp_agents());
  const std::size_t tok = std::size_t(c.token_dim());
  b.dx = AlignedFloats(M * tok);
  b.dout = AlignedFloats(M * tok);
  b.h = AlignedFloats(M * D);
  // Every time of a plan's schedule (DFP: 1, 0, and t_k, t_k^beta per call).
  table_rows_ = std::max(int(M), c.arch == Arch::dfp ? 2 * (max_steps_ + 1) + 2 : max_steps_ + 1);
  const std::size_t TR = std::size_t(table_rows_);
  b.y = AlignedFloats(TR * D);
  b.sy = AlignedFloats(TR * D);
  b.tfeat = AlignedFloats(TR * kTimeFeatures);
  b.ttmp = AlignedFloats(TR * D);
  b.mtab = AlignedFloats(std::size_t(c.decoder_depth) * TR * std::size_t(ada_width()));
  b.ftab = AlignedFloats(TR * 2 * D);
  b.gates = AlignedFloats(M * 3 * D);
  b.px = AlignedFloats(M * tok);
  b.hp = AlignedFloats(M * D);
  b.hcur = AlignedFloats(std::size_t(D));
  b.rowt.assign(M, 0);
  b.rtimes.assign(M, 0.0);
  b.times.assign(TR, 0.0);
  sched_.reset(c.sampler.t_max, c.sampler.t_0, max_steps_);  // sized once for the largest grid
  b.a = AlignedFloats(M * D);
  b.dqkv = AlignedFloats(M * 3 * D);
  b.dq = AlignedFloats(M * 3 * D);
  b.do_ = AlignedFloats(M * D);
  b.dhidden = AlignedFloats(M * std::max(4 * D, kPreprojHidden));
  b.fin = AlignedFloats(M * 4 * D);
  b.dmask.resize(M);
  // Per thread: attention scores, and the [tokens][channels] pair of
  // buffers of a token MLP.
  const std::size_t item = std::size_t(std::max(kMixerTokens * kMixerChannels, kRouteTokens * kRouteChannels));
  for (int i = 0; i < team_.size(); ++i) {
    b.scratch.emplace_back(std::max(std::size_t(std::max<std::size_t>(Nc, M)), M * kernels::packed_ld(Nc)) + 16);
    b.scratch_ptrs.push_back(b.scratch.back().data());  // the heap block stays where it is when the vector grows
    b.tz.emplace_back(item);
    b.th.emplace_back(item);
    solo_.push_back(std::make_unique<Team>(1, std::vector<int>{}));
  }

  b.state = AlignedFloats(M * tok);
  b.x0 = AlignedFloats(M * tok);
  b.prev0 = AlignedFloats(M * tok);
  b.prev1 = AlignedFloats(M * tok);
  b.hist = AlignedFloats(std::size_t(std::max(1, c.history_len)) * 4);
  b.cur = AlignedFloats(std::size_t(c.dp_agents()) * 4 + 4);
  b.noise_T = AlignedFloats(M * tok);
  b.noise_u = AlignedFloats(M * tok);
  b.noise_g = AlignedFloats(M * tok);
  b.fused = AlignedFloats(M * tok);
  b.stitched = AlignedFloats(std::size_t(c.dp_agents()) * c.future_len * 4 + std::size_t(c.future_len) * 4);
}

Session::~Session() = default;

const char* Session::kernel_path() const { return gen_ ? gen_->generator : "generic"; }

// ---------------------------------------------------------------------------
// Op wrappers: split the work, call the kernels.

namespace {
// Slices per team member of the encoder's loops over equal items and rows.
constexpr int kSlicesPerMember = 4;
}  // namespace

void Session::linear(int m, const float* x, int ldx, const rt::Lin& w, const Epilogue& e, float* y, int ldy, int n0,
                     int n1) {
  if (m <= 0 || n1 <= n0) return;
  const long work = long(m) * (n1 - n0) * w.p.k;
  if (m >= 32 * team_.size()) {
    // Tall (encoder): each thread streams its rows against all the weights.
    // Whole 12-row register tiles (a multiple of every ISA's tile height),
    // four slices per member so that a preempted member's rows move over.
    team_.split(
        m, 12, work,
        [&](int b, int en, int) {
          Epilogue eb = e;
          if (eb.gate) eb.gate += std::size_t(b) * e.ldg;
          if (eb.row_bias) eb.row_bias += b;
          kernels::gemm(en - b, x + std::size_t(b) * ldx, ldx, w.p, eb, y + std::size_t(b) * ldy, ldy, n0, n1);
        },
        kSlicesPerMember);
  } else {
    // Short (decoder): each thread reads half the weights, by output columns.
    team_.split(n1 - n0, kernels::kPackAlign, work, [&](int b, int en, int) {
      kernels::gemm(m, x, ldx, w.p, e, y, ldy, n0 + b, n0 + en);
    });
  }
}

void Session::mlp(int m, const float* x, int ldx, const rt::Mlp& w, float* y, int ldy, const Epilogue& e2) {
  float* hid = b_->dhidden.data();
  // The encoder's MLPs are far larger than the decoder's hidden buffer.
  const std::size_t need = std::size_t(m) * std::size_t(w.fc1.p.n);
  if (need > b_->dhidden.size()) hid = b_->s3.data();
  if (need > b_->s3.size()) throw Error("internal: mlp hidden buffer too small");
  Epilogue e1;
  e1.act = w.act;
  linear(m, x, ldx, w.fc1, e1, hid, w.fc1.p.n, 0, w.fc1.p.n);
  linear(m, hid, w.fc1.p.n, w.fc2, e2, y, ldy, 0, w.fc2.p.n);
}

void Session::layernorm(int m, const float* x, int ldx, const rt::Norm& w, const float* shift, const float* scale,
                        int ldm, float* y, int ldy) {
  if (m <= 0) return;
  team_.split(m, 1, long(m) * w.n * 4, [&](int b, int e, int) {
    kernels::layernorm(e - b, w.n, x + std::size_t(b) * ldx, ldx, w.w, w.b, 1e-5f,
                       shift ? shift + std::size_t(b) * ldm : nullptr, scale ? scale + std::size_t(b) * ldm : nullptr,
                       ldm, y + std::size_t(b) * ldy, ldy);
  });
}

void Session::cross_kv(std::size_t blk) {
  const int D = c_.hidden_dim, Nc = c_.context_tokens(), ldkt = kernels::packed_ld(Nc);
  Buffers& b = *b_;
  linear(Nc, b.C.data(), D, w_.dit[blk].cross.in, Epilogue{}, b.kv[blk].data(), 3 * D, D, 3 * D);
  kernels::transpose(Nc, D, b.kv[blk].data() + D, 3 * D, b.kt[blk].data(), ldkt);
}

void Session::cross_attention(std::size_t blk, int m, const float* q, float* o) {
  const int D = c_.hidden_dim, Nc = c_.context_tokens(), heads = c_.num_heads, dh = D / heads;
  const float scale = float(1.0 / std::sqrt(double(dh)));
  const float* kt = b_->kt[blk].data();
  const float* v = b_->kv[blk].data() + 2 * D;
  team_.split(heads, 1, long(heads) * m * Nc * dh * 2, [&](int h0, int h1, int thread) {
    kernels::attention_kt(m, Nc, dh, scale, q, D, kt, kernels::packed_ld(Nc), v, 3 * D, o, D, h0, h1,
                          b_->scratch[std::size_t(thread)].data());
  });
}

// `groups` independent attentions of lq queries each (rows g*lq ..), over
// lk keys each (rows g*lk .., or the same keys for every group when shared_kv).
void Session::attention(int groups, int lq, int lk, const float* q, int ldq, const float* k, int ldk, const float* v,
                        int ldv, const std::uint8_t* key_mask, float* o, int ldo, bool shared_kv) {
  const int heads = c_.num_heads, dh = c_.hidden_dim / heads;
  const float scale = float(1.0 / std::sqrt(double(dh)));
  const int work_items = groups * heads;
  team_.split(work_items, 1, long(work_items) * lq * lk * dh * 2, [&](int b, int e, int thread) {
    float* scratch = b_->scratch[std::size_t(thread)].data();
    for (int wi = b; wi < e; ++wi) {
      const int g = wi / heads, h = wi % heads;
      const std::size_t ko = shared_kv ? 0 : std::size_t(g) * lk;
      kernels::attention(lq, lk, heads, dh, scale, q + std::size_t(g) * lq * ldq, ldq, k + ko * ldk, ldk,
                         v + ko * ldv, ldv, key_mask ? key_mask + (shared_kv ? 0 : std::size_t(g) * lk) : nullptr,
                         o + std::size_t(g) * lq * ldo, ldo, h, h + 1, scratch);
    }
  });
}

namespace {

bool any_nonzero(const float* x, int n) {
  for (int i = 0; i < n; ++i)
    if (x[i] != 0.0f) return true;
  return false;
}

// Mean over `tokens` rows of `channels` columns, in row order.
void mean_rows(int tokens, int channels, const float* x, float* out) {
  for (int c = 0; c < channels; ++c) out[c] = 0.0f;
  for (int t = 0; t < tokens; ++t) {
    const float* row = x + std::size_t(t) * channels;
    for (int c = 0; c < channels; ++c) out[c] += row[c];
  }
  for (int c = 0; c < channels; ++c) out[c] /= float(tokens);
}

}  // namespace

// One item, one thread: y (+)= W2 . gelu(W1 . z + b1) + b2 with z
// [in][channels]. The weights [out][in] are the GEMM's left operand and the
// activations its right one, already in the [K][N] layout the kernel reads.
void Session::token_mlp(const rt::TokenMlp& w, int channels, const float* z, float* hid, float* y, bool accumulate) {
  kernels::PackedLinear zb{z, nullptr, w.in, channels, channels};
  Epilogue up;
  up.act = kernels::Act::gelu_erf;
  up.row_bias = w.b1;
  kernels::gemm(w.hidden, w.w1, w.in, zb, up, hid, channels, 0, channels);
  kernels::PackedLinear hb{hid, nullptr, w.hidden, channels, channels};
  Epilogue e;
  e.accumulate = accumulate;
  e.row_bias = w.b2;
  kernels::gemm(w.out, w.w2, w.hidden, hb, e, y, channels, 0, channels);
}

// The token half of DP's MixerBlock on one item x [tokens][channels]:
// x += tokens_mlp(norm1(x)^T)^T, computed as W . norm1(x) without transposes.
void Session::mixer_item(const rt::Mixer& w, float* x, float* z, float* hid) {
  if (gen_ && gen_->mixer_tokens) {
    gen_->mixer_tokens({&w, x, z, hid});
    return;
  }
  kernels::layernorm(w.n_tokens, w.n_channels, x, w.n_channels, w.norm1.w, w.norm1.b, 1e-5f, nullptr, nullptr, 0, z,
                     w.n_channels);
  token_mlp(w.tokens, w.n_channels, z, hid, x, true);
}

// feat [items][steps][features] -> pooled [items][128]: channel MLP, token
// MLP, the mixer blocks, mean over tokens.
void Session::mixer_encoder(const rt::MixerEncoder& w, int items, int steps, int features, float* pooled) {
  if (items <= 0) return;
  const int Ch = kMixerChannels, T = kMixerTokens;
  Buffers& b = *b_;
  float* pre = b.s0.data();  // [items][steps][Ch]
  float* x = b.s1.data();    // [items][T][Ch]
  float* z = b.s2.data();    // [items][T][Ch]
  mlp(items * steps, b.feat.data(), features, w.channel_pre, pre, Ch, Epilogue{});
  const std::size_t is = std::size_t(T) * Ch;
  const long item_work = long(T) * Ch * (steps + T);
  team_.split(
      items, 1, long(items) * item_work,
      [&](int i0, int i1, int th) {
        for (int i = i0; i < i1; ++i)
          token_mlp(w.token_pre, Ch, pre + std::size_t(i) * steps * Ch, b.th[std::size_t(th)].data(), x + i * is,
                    false);
      },
      kSlicesPerMember);
  Epilogue acc;
  acc.accumulate = true;
  for (const auto& blk : w.blocks) {
    team_.split(
        items, 1, long(items) * 2 * T * T * Ch,
        [&](int i0, int i1, int th) {
          for (int i = i0; i < i1; ++i)
            mixer_item(blk, x + i * is, b.tz[std::size_t(th)].data(), b.th[std::size_t(th)].data());
        },
        kSlicesPerMember);
    // The channel half over every item at once: x += channels_mlp(norm2(x)).
    layernorm(items * T, x, Ch, blk.norm2, nullptr, nullptr, 0, z, Ch);
    mlp(items * T, z, Ch, blk.channels, x, Ch, acc);
  }
  for (int i = 0; i < items; ++i) mean_rows(T, Ch, x + i * is, pooled + std::size_t(i) * Ch);
}

// ---------------------------------------------------------------------------
// Normalisation (MODEL.md section 2)

void Session::normalise(const Scene& scene) {
  const Config& c = c_;
  auto obs = [&](const char* key, float* out, int features) {
    const SceneArray* a = scene.find(key);
    const std::size_t n = a->data.size();
    std::memcpy(out, a->data.data(), n * sizeof(float));
    auto it = c.observation_normalizer.find(key);
    if (it == c.observation_normalizer.end()) return;
    const Normalizer& s = it->second;
    for (std::size_t r = 0; r < n / std::size_t(features); ++r) {
      float* row = out + r * features;
      if (!any_nonzero(row, features)) continue;  // padding stays zero
      for (int f = 0; f < features; ++f) row[f] = (row[f] - s.mean[std::size_t(f)]) / s.std[std::size_t(f)];
    }
  };
  Buffers& b = *b_;
  obs("ego_current_state", b.ego.data(), kEgoFeatures);
  obs("neighbor_agents_past", b.agents.data(), kAgentFeatures);
  obs("static_objects", b.statics.data(), kStaticFeatures);
  obs("lanes", b.lanes.data(), kLaneFeatures);
  obs("lanes_speed_limit", b.speed.data(), 1);
  obs("lanes_has_speed_limit", b.has_speed.data(), 1);
  obs("route_lanes", b.route.data(), kLaneFeatures);
  if (c.arch == Arch::dfp) {
    // History and current point through the ego state normaliser, from the raw values.
    const SceneArray* past = scene.find("ego_agent_past");
    const int pf = int(past->shape[1]);
    const Normalizer& s = c.state_normalizer[0];
    for (int i = 0; i < c.history_len; ++i) {
      const float* row = past->data.data() + std::size_t(c.time_len - 1 - c.history_len + i) * pf;
      for (int f = 0; f < 4; ++f) b.hist.data()[i * 4 + f] = (row[f] - s.mean[std::size_t(f)]) / s.std[std::size_t(f)];
    }
    const float* cur = scene.find("ego_current_state")->data.data();
    for (int f = 0; f < 4; ++f) b.cur.data()[f] = (cur[f] - s.mean[std::size_t(f)]) / s.std[std::size_t(f)];
  } else {
    // DP: current states from the observation-normalised inputs.
    const int P = c.dp_agents(), T = c.time_len;
    for (int f = 0; f < 4; ++f) b.cur.data()[f] = b.ego.data()[f];
    for (int p = 1; p < P; ++p) {
      const float* row = b.agents.data() + (std::size_t(p - 1) * T + (T - 1)) * kAgentFeatures;
      for (int f = 0; f < 4; ++f) b.cur.data()[p * 4 + f] = row[f];
      b.dmask[std::size_t(p)] = !any_nonzero(row, 4);
    }
    b.dmask[0] = 0;
  }
}

// ---------------------------------------------------------------------------
// Encoder (MODEL.md section 3)

void Session::run_encoder() {
  const Config& c = c_;
  Buffers& b = *b_;
  const int D = c.hidden_dim, Nc = c.context_tokens(), T = c.time_len;
  const int Ch = kMixerChannels;
  float* tokens = b.tokens.data();
  float* pos = b.pos.data();
  std::memset(tokens, 0, sizeof(float) * std::size_t(Nc) * D);
  std::memset(pos, 0, sizeof(float) * std::size_t(Nc) * 7);
  std::fill(b.invalid.begin(), b.invalid.end(), std::uint8_t(1));
  Epilogue acc;
  acc.accumulate = true;

  // Agents: step valid = any of the first 8 features non-zero.
  int n = 0;
  for (int a = 0; a < c.agent_num; ++a) {
    const float* ag = b.agents.data() + std::size_t(a) * T * kAgentFeatures;
    bool valid = false;
    for (int t = 0; t < T; ++t) {
      const float* st = ag + std::size_t(t) * kAgentFeatures;
      const bool sv = any_nonzero(st, 8);
      valid |= sv;
      float* f = b.feat.data() + (std::size_t(n) * T + t) * 9;
      std::memcpy(f, st, 8 * sizeof(float));
      f[8] = sv ? 1.0f : 0.0f;
    }
    if (!valid) continue;
    const float* last = ag + std::size_t(T - 1) * kAgentFeatures;
    std::memcpy(b.side.data() + std::size_t(n) * 3, last + 8, 3 * sizeof(float));
    float* p = pos + std::size_t(a) * 7;
    std::memcpy(p, last, 4 * sizeof(float));
    p[4] = 1.0f;
    b.invalid[std::size_t(a)] = 0;
    b.index[std::size_t(n++)] = a;
  }
  if (n > 0) {
    mixer_encoder(w_.agents, n, T, 9, b.pooled.data());
    linear(n, b.side.data(), 3, w_.agents.type_emb, acc, b.pooled.data(), Ch, 0, Ch);
    layernorm(n, b.pooled.data(), Ch, w_.agents.norm, nullptr, nullptr, 0, b.pooled.data(), Ch);
    mlp(n, b.pooled.data(), Ch, w_.agents.emb_project, b.emb.data(), D, Epilogue{});
    for (int i = 0; i < n; ++i)
      std::memcpy(tokens + std::size_t(b.index[std::size_t(i)]) * D, b.emb.data() + std::size_t(i) * D,
                  sizeof(float) * D);
  }

  // Static objects.
  const int S = c.static_objects_num, s0 = c.agent_num;
  n = 0;
  for (int i = 0; i < S; ++i) {
    const float* o = b.statics.data() + std::size_t(i) * kStaticFeatures;
    if (!any_nonzero(o, kStaticFeatures)) continue;
    std::memcpy(b.feat.data() + std::size_t(n) * kStaticFeatures, o, sizeof(float) * kStaticFeatures);
    float* p = pos + std::size_t(s0 + i) * 7;
    std::memcpy(p, o, 4 * sizeof(float));
    p[5] = 1.0f;
    b.invalid[std::size_t(s0 + i)] = 0;
    b.index[std::size_t(n++)] = s0 + i;
  }
  if (n > 0) {
    mlp(n, b.feat.data(), kStaticFeatures, w_.statics, b.emb.data(), D, Epilogue{});
    for (int i = 0; i < n; ++i)
      std::memcpy(tokens + std::size_t(b.index[std::size_t(i)]) * D, b.emb.data() + std::size_t(i) * D,
                  sizeof(float) * D);
  }

  // Lanes.
  const int LL = c.lane_len, l0 = c.agent_num + S;
  n = 0;
  for (int l = 0; l < c.lane_num; ++l) {
    const float* ln = b.lanes.data() + std::size_t(l) * LL * kLaneFeatures;
    bool valid = false;
    for (int t = 0; t < LL; ++t) {
      const float* st = ln + std::size_t(t) * kLaneFeatures;
      valid |= any_nonzero(st, 8);
      std::memcpy(b.feat.data() + (std::size_t(n) * LL + t) * 8, st, 8 * sizeof(float));
    }
    if (!valid) continue;
    std::memcpy(b.side.data() + std::size_t(n) * 4, ln + 8, 4 * sizeof(float));  // traffic light at step 0
    const float* mid = ln + std::size_t(LL / 2) * kLaneFeatures;
    float* p = pos + std::size_t(l0 + l) * 7;
    const double h = std::atan2(double(mid[3]), double(mid[2]));
    p[0] = mid[0], p[1] = mid[1], p[2] = float(std::cos(h)), p[3] = float(std::sin(h)), p[6] = 1.0f;
    b.invalid[std::size_t(l0 + l)] = 0;
    b.index[std::size_t(n++)] = l;
  }
  if (n > 0) {
    mixer_encoder(w_.lanes, n, LL, 8, b.pooled.data());
    const rt::Lin& sp = w_.lanes.speed_emb;
    for (int i = 0; i < n; ++i) {
      const int l = b.index[std::size_t(i)];
      float* p = b.pooled.data() + std::size_t(i) * Ch;
      if (b.has_speed.data()[l] != 0.0f) {
        // Linear(1 -> 128): the packed W^T is one row.
        const float v = b.speed.data()[l];
        for (int ch = 0; ch < Ch; ++ch) p[ch] += sp.p.wt[ch] * v + sp.p.bias[ch];
      } else {
        for (int ch = 0; ch < Ch; ++ch) p[ch] += w_.lanes.unknown_speed[ch];
      }
    }
    linear(n, b.side.data(), 4, w_.lanes.traffic_emb, acc, b.pooled.data(), Ch, 0, Ch);
    layernorm(n, b.pooled.data(), Ch, w_.lanes.norm, nullptr, nullptr, 0, b.pooled.data(), Ch);
    mlp(n, b.pooled.data(), Ch, w_.lanes.emb_project, b.emb.data(), D, Epilogue{});
    for (int i = 0; i < n; ++i)
      std::memcpy(tokens + std::size_t(l0 + b.index[std::size_t(i)]) * D, b.emb.data() + std::size_t(i) * D,
                  sizeof(float) * D);
  }

  // Fusion: + pos_emb on valid tokens, self-attention blocks, norm.
  linear(Nc, pos, 7, w_.pos_emb, Epilogue{}, b.pe.data(), D, 0, D);
  for (int i = 0; i < Nc; ++i) {
    if (b.invalid[std::size_t(i)]) continue;
    float* t = tokens + std::size_t(i) * D;
    const float* e = b.pe.data() + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) t[d] += e[d];
  }
  b.mask = b.invalid;
  b.mask[0] = 0;
  for (const auto& blk : w_.fusion) {
    if (gen_ && gen_->fusion_block) {
      gen_->fusion_block({&blk, Nc, tokens, b.mask.data(), b.z.data(), b.qkv.data(), b.attn_o.data(),
                          b.hidden.data(), b.scratch_ptrs.data(), &team_});
      continue;
    }
    layernorm(Nc, tokens, D, blk.norm1, nullptr, nullptr, 0, b.z.data(), D);
    // Queries from norm1(x); keys and values from the un-normalised x.
    linear(Nc, b.z.data(), D, blk.attn.in, Epilogue{}, b.qkv.data(), 3 * D, 0, D);
    linear(Nc, tokens, D, blk.attn.in, Epilogue{}, b.qkv.data(), 3 * D, D, 3 * D);
    attention(1, Nc, Nc, b.qkv.data(), 3 * D, b.qkv.data() + D, 3 * D, b.qkv.data() + 2 * D, 3 * D, b.mask.data(),
              b.attn_o.data(), D, true);
    linear(Nc, b.attn_o.data(), D, blk.attn.out, acc, tokens, D, 0, D);
    layernorm(Nc, tokens, D, blk.norm2, nullptr, nullptr, 0, b.z.data(), D);
    Epilogue e1;
    e1.act = blk.mlp.act;
    linear(Nc, b.z.data(), D, blk.mlp.fc1, e1, b.hidden.data(), 4 * D, 0, 4 * D);
    linear(Nc, b.hidden.data(), 4 * D, blk.mlp.fc2, acc, tokens, D, 0, D);
  }
  layernorm(Nc, tokens, D, w_.fusion_norm, nullptr, nullptr, 0, b.C.data(), D);

  route();
}

void Session::route() {
  const Config& c = c_;
  Buffers& b = *b_;
  const int D = c.hidden_dim, RP = c.route_num * c.route_len;
  bool any = false;
  for (int i = 0; i < RP; ++i) {
    const float* src = b.route.data() + std::size_t(i) * kLaneFeatures;
    std::memcpy(b.route_pts.data() + std::size_t(i) * 4, src, 4 * sizeof(float));
    any |= any_nonzero(src, 4);
  }
  if (!any) {
    std::memset(b.r.data(), 0, sizeof(float) * D);
    return;
  }
  const int Ch = kRouteChannels, T = kRouteTokens;
  float* pre = b.s0.data();  // [RP][Ch]
  float* x = b.s1.data();    // [T][Ch]
  mlp(RP, b.route_pts.data(), 4, w_.route_channel_pre, pre, Ch, Epilogue{});
  token_mlp(w_.route_token_pre, Ch, pre, b.th[0].data(), x, false);
  mixer_item(w_.route_mixer, x, b.tz[0].data(), b.th[0].data());
  Epilogue acc;
  acc.accumulate = true;
  layernorm(T, x, Ch, w_.route_mixer.norm2, nullptr, nullptr, 0, b.s2.data(), Ch);
  mlp(T, b.s2.data(), Ch, w_.route_mixer.channels, x, Ch, acc);
  float* pooled = b.pooled.data();
  mean_rows(T, Ch, x, pooled);
  layernorm(1, pooled, Ch, w_.route_norm, nullptr, nullptr, 0, pooled, Ch);
  mlp(1, pooled, Ch, w_.route_emb, b.r.data(), D, Epilogue{});
}

// ---------------------------------------------------------------------------
// Denoisers (MODEL.md sections 4 and 6)

void Session::condition(int rows, const double* t) {
  const int D = c_.hidden_dim, half = kTimeFeatures / 2;
  Buffers& b = *b_;
  for (int i = 0; i < rows; ++i) {
    float* f = b.tfeat.data() + std::size_t(i) * kTimeFeatures;
    for (int k = 0; k < half; ++k) {
      const double arg = t[i] * std::exp(-std::log(10000.0) * k / half);
      f[k] = float(std::cos(arg));
      f[half + k] = float(std::sin(arg));
    }
  }
  Epilogue silu;
  silu.act = kernels::Act::silu;
  linear(rows, b.tfeat.data(), kTimeFeatures, w_.t_mlp0, silu, b.ttmp.data(), D, 0, D);
  linear(rows, b.ttmp.data(), D, w_.t_mlp2, Epilogue{}, b.y.data(), D, 0, D);
  for (int i = 0; i < rows; ++i) {
    float* y = b.y.data() + std::size_t(i) * D;
    float* sy = b.sy.data() + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) {
      y[d] += b.r.data()[d];
      sy[d] = y[d];
    }
  }
  kernels::activate(kernels::Act::silu, rows * D, b.sy.data());
}

namespace {

Epilogue gated(const float* gate, int ldg) {
  Epilogue e;
  e.gate = gate;
  e.ldg = ldg;
  e.accumulate = true;
  return e;
}

}  // namespace

// Block `blk` on the `branches` x `tokens` rows from row r0 of every
// row-indexed buffer, split over `team`, with member `member`'s attention
// scratch first (0 for team_ itself, whose members index from there).
gen::DitCall Session::dit_call(std::size_t blk, int r0, int branches, int tokens, const int* rowt,
                               const std::uint8_t* key_mask, Team& team, int member) {
  Buffers& b = *b_;
  const int D = c_.hidden_dim, Nc = c_.context_tokens();
  const std::size_t R = std::size_t(r0);
  return {&w_.dit[blk], branches, tokens, branches * tokens, b.h.data() + R * D, block_table(blk), ada_width(),
          rowt + r0, b.kv[blk].data(), Nc, b.kt[blk].data(), kernels::packed_ld(Nc), key_mask,
          b.a.data() + R * D, b.dqkv.data() + R * 3 * D, b.dq.data() + R * D, b.do_.data() + R * D,
          b.dhidden.data() + R * 4 * D, b.gates.data() + R * 3 * D, b.scratch_ptrs.data() + member, &team};
}

int Session::ada_width() const { return (c_.arch == Arch::dfp ? 9 : 6) * c_.hidden_dim; }

float* Session::block_table(std::size_t blk) {
  return b_->mtab.data() + blk * std::size_t(table_rows_) * std::size_t(ada_width());
}

// Every block's adaLN modulation and the final layer's (shift, scale) for
// `rows` conditioned times (b.sy), into the tables: one batched GEMM per
// block instead of one per denoiser call.
void Session::modulation_tables(int rows) {
  const int D = c_.hidden_dim, A = ada_width();
  for (std::size_t blk = 0; blk < w_.dit.size(); ++blk)
    linear(rows, b_->sy.data(), D, w_.dit[blk].ada, Epilogue{}, block_table(blk), A, 0, A);
  linear(rows, b_->sy.data(), D, w_.final_layer.ada, Epilogue{}, b_->ftab.data(), 2 * D, 0, 2 * D);
}

// LayerNorm of h, modulated per row by table row rowt[r] (shift at column
// `shift`, scale at `shift + D` of a row of `ld` floats). Rows that share a
// time share a table row: each run is one call with the row broadcast.
void Session::layernorm_modulated(int m, const float* h, const rt::Norm& w, const float* table, int ld, int shift,
                                  const int* rowt, float* out) {
  const int D = c_.hidden_dim;
  for (int r0 = 0; r0 < m;) {
    int r1 = r0 + 1;
    while (r1 < m && rowt[r1] == rowt[r0]) ++r1;
    const float* row = table + std::size_t(rowt[r0]) * ld;
    kernels::layernorm(r1 - r0, D, h + std::size_t(r0) * D, D, w.w, w.b, 1e-5f, row + shift, row + shift + D, 0,
                       out + std::size_t(r0) * D, D);
    r0 = r1;
  }
}

// x [branches * N][4L]: branch rows [history; current; futures]. The
// current token's preproj is cached per plan (b.hcur) and the futures',
// the same in both branches, computed once per call; with `recompute_`
// every row is computed as is.
void Session::denoise_dfp(int branches, const float* x, const int* rowt, float* out) {
  const Config& c = c_;
  Buffers& b = *b_;
  const int D = c.hidden_dim, N = c.dfp_tokens(), M = branches * N, tok = c.token_dim();
  const int NH = c.history_chunks(), NF = c.future_chunks();
  float* h = b.h.data();
  if (recompute_) {
    mlp(M, x, tok, w_.preproj, h, D, Epilogue{});
  } else {
    // Rows [history of each branch; futures], then assembled.
    float* px = b.px.data();
    for (int br = 0; br < branches; ++br)
      std::memcpy(px + std::size_t(br) * NH * tok, x + std::size_t(br) * N * tok, sizeof(float) * NH * tok);
    std::memcpy(px + std::size_t(branches) * NH * tok, x + std::size_t(NH + 1) * tok, sizeof(float) * NF * tok);
    const int P = branches * NH + NF;
    float* hp = b.hp.data();
    mlp(P, px, tok, w_.preproj, hp, D, Epilogue{});
    for (int br = 0; br < branches; ++br)
      for (int i = 0; i < N; ++i) {
        const float* src = i < NH ? hp + std::size_t(br * NH + i) * D
                           : i == NH ? b.hcur.data()
                                     : hp + std::size_t(branches * NH + i - NH - 1) * D;
        std::memcpy(h + std::size_t(br * N + i) * D, src, sizeof(float) * D);
      }
  }
  for (int i = 0; i < M; ++i) {
    const float* e = w_.token_embedding + std::size_t(i % N) * D;
    float* hi = h + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) hi[d] += e[d];
  }
  if (by_branch(branches)) {
    // One team step for every block and the final layer: each member runs a
    // whole branch (its rows need no other row after the preproj), on a
    // one-member team, so no hand-off per op. Same bits as the column split:
    // every kernel's result per row does not depend on the rows beside it.
    team_.split(branches, 1, long(M) * 16 * D * D * c.decoder_depth, [&](int b0, int b1, int member) {
      for (int br = b0; br < b1; ++br) generated_rows(br * N, N, rowt, out, *solo_[std::size_t(member)], member);
    });
    return;
  }
  if (gen_ && gen_->dit_block && gen_->final_layer) {
    generated_rows(0, M, rowt, out, team_, 0);
    return;
  }
  const int A = ada_width();
  float* gates = b.gates.data();  // [M][3D]: gate1, gate2, gate3 of each row
  for (std::size_t blk = 0; blk < w_.dit.size(); ++blk) {
    const rt::DitBlock& w = w_.dit[blk];
    const float* tab = block_table(blk);
    copy_gates(blk, 0, M, rowt);
    if (gen_ && gen_->dit_block) {
      gen_->dit_block(dit_call(blk, 0, branches, N, rowt, nullptr, team_, 0));
      continue;
    }
    // Self-attention over the N tokens of each branch.
    layernorm_modulated(M, h, w.norm1, tab, A, 0, rowt, b.a.data());
    linear(M, b.a.data(), D, w.attn.in, Epilogue{}, b.dqkv.data(), 3 * D, 0, 3 * D);
    attention(branches, N, N, b.dqkv.data(), 3 * D, b.dqkv.data() + D, 3 * D, b.dqkv.data() + 2 * D, 3 * D, nullptr,
              b.do_.data(), D, false);
    linear(M, b.do_.data(), D, w.attn.out, gated(gates, 3 * D), h, D, 0, D);
    // Cross-attention over the cached K/V of C (no key mask, as in DP).
    layernorm_modulated(M, h, w.norm2, tab, A, 3 * D, rowt, b.a.data());
    linear(M, b.a.data(), D, w.cross.in, Epilogue{}, b.dq.data(), D, 0, D);
    cross_attention(blk, M, b.dq.data(), b.do_.data());
    linear(M, b.do_.data(), D, w.cross.out, gated(gates + D, 3 * D), h, D, 0, D);
    // MLP.
    layernorm_modulated(M, h, w.norm3, tab, A, 6 * D, rowt, b.a.data());
    Epilogue e1;
    e1.act = w.mlp.act;
    linear(M, b.a.data(), D, w.mlp.fc1, e1, b.dhidden.data(), 4 * D, 0, 4 * D);
    linear(M, b.dhidden.data(), 4 * D, w.mlp.fc2, gated(gates + 2 * D, 3 * D), h, D, 0, D);
  }
  final_layer(M, rowt, out);
}

// DFP: each member takes whole branches when there are as many branches as
// members and the generated blocks exist (they take any team).
bool Session::by_branch(int branches) const {
  return c_.arch == Arch::dfp && branches > 1 && branches == team_.size() && gen_ && gen_->dit_block &&
         gen_->final_layer;
}

// Row r's gate1, gate2, gate3 from table row rowt[r] of block `blk`, rows [r0, r0 + rows).
void Session::copy_gates(std::size_t blk, int r0, int rows, const int* rowt) {
  const int D = c_.hidden_dim, A = ada_width();
  const float* tab = block_table(blk);
  for (int r = r0; r < r0 + rows; ++r) {
    const float* row = tab + std::size_t(rowt[r]) * A;
    float* g = b_->gates.data() + std::size_t(r) * 3 * D;
    std::memcpy(g, row + 2 * D, sizeof(float) * D);
    std::memcpy(g + D, row + 5 * D, sizeof(float) * D);
    std::memcpy(g + 2 * D, row + 8 * D, sizeof(float) * D);
  }
}

// The generated DiT blocks and final layer on rows [r0, r0 + rows) of h
// (whole branches), split over `team`; `member` (of team_) picks the
// attention scratch of a one-member team.
void Session::generated_rows(int r0, int rows, const int* rowt, float* out, Team& team, int member) {
  const Config& c = c_;
  Buffers& b = *b_;
  const int D = c.hidden_dim, N = c.dfp_tokens();
  const std::size_t R = std::size_t(r0);
  for (std::size_t blk = 0; blk < w_.dit.size(); ++blk) {
    copy_gates(blk, r0, rows, rowt);
    gen_->dit_block(dit_call(blk, r0, rows / N, N, rowt, nullptr, team, member));
  }
  gen_->final_layer({&w_.final_layer, rows, b.h.data() + R * D, b.ftab.data(), rowt + r0, b.a.data() + R * D,
                     b.fin.data() + R * 4 * D, out + R * c.token_dim(), &team});
}

void Session::final_layer(int m, const int* rowt, float* out) {
  const int D = c_.hidden_dim, tok = c_.token_dim();
  Buffers& b = *b_;
  const rt::FinalLayer& f = w_.final_layer;
  if (gen_ && gen_->final_layer) {
    gen_->final_layer({&f, m, b.h.data(), b.ftab.data(), rowt, b.a.data(), b.fin.data(), out, &team_});
    return;
  }
  layernorm_modulated(m, b.h.data(), f.norm_final, b.ftab.data(), 2 * D, 0, rowt, b.a.data());
  layernorm(m, b.a.data(), D, f.proj0, nullptr, nullptr, 0, b.a.data(), D);
  Epilogue gt;
  gt.act = kernels::Act::gelu_tanh;
  linear(m, b.a.data(), D, f.proj1, gt, b.fin.data(), 4 * D, 0, 4 * D);
  layernorm(m, b.fin.data(), 4 * D, f.proj3, nullptr, nullptr, 0, b.fin.data(), 4 * D);
  linear(m, b.fin.data(), 4 * D, f.proj4, Epilogue{}, out, tok, 0, tok);
}

// x [P][(1+F)*4], one time for every token: table row `tidx` broadcast.
void Session::denoise_dp(const float* x, int tidx, float* out) {
  const Config& c = c_;
  Buffers& b = *b_;
  const int D = c.hidden_dim, M = c.dp_agents(), tok = c.token_dim();
  float* h = b.h.data();
  mlp(M, x, tok, w_.preproj, h, D, Epilogue{});
  for (int i = 0; i < M; ++i) {
    const float* e = w_.token_embedding + std::size_t(i == 0 ? 0 : 1) * D;
    float* hi = h + std::size_t(i) * D;
    for (int d = 0; d < D; ++d) hi[d] += e[d];
  }
  const int A = ada_width();
  int* rowt = b.rowt.data();
  for (int r = 0; r < M; ++r) rowt[r] = tidx;
  Epilogue store;  // DP's cross-attention and mlp2 replace h: no residual
  for (std::size_t blk = 0; blk < w_.dit.size(); ++blk) {
    const rt::DitBlock& w = w_.dit[blk];
    if (gen_ && gen_->dit_block) {
      gen_->dit_block(dit_call(blk, 0, 1, M, rowt, b.dmask.data(), team_, 0));
      continue;
    }
    const float* mod = block_table(blk) + std::size_t(tidx) * A;
    layernorm(M, h, D, w.norm1, mod, mod + D, 0, b.a.data(), D);
    linear(M, b.a.data(), D, w.attn.in, Epilogue{}, b.dqkv.data(), 3 * D, 0, 3 * D);
    attention(1, M, M, b.dqkv.data(), 3 * D, b.dqkv.data() + D, 3 * D, b.dqkv.data() + 2 * D, 3 * D, b.dmask.data(),
              b.do_.data(), D, true);
    linear(M, b.do_.data(), D, w.attn.out, gated(mod + 2 * D, 0), h, D, 0, D);
    layernorm(M, h, D, w.norm2, mod + 3 * D, mod + 4 * D, 0, b.a.data(), D);
    Epilogue e1;
    e1.act = w.mlp.act;
    linear(M, b.a.data(), D, w.mlp.fc1, e1, b.dhidden.data(), 4 * D, 0, 4 * D);
    linear(M, b.dhidden.data(), 4 * D, w.mlp.fc2, gated(mod + 5 * D, 0), h, D, 0, D);
    layernorm(M, h, D, w.norm3, nullptr, nullptr, 0, b.a.data(), D);
    linear(M, b.a.data(), D, w.cross.in, Epilogue{}, b.dq.data(), D, 0, D);
    cross_attention(blk, M, b.dq.data(), b.do_.data());
    linear(M, b.do_.data(), D, w.cross.out, store, h, D, 0, D);
    layernorm(M, h, D, w.norm4, nullptr, nullptr, 0, b.a.data(), D);
    e1.act = w.mlp2.act;
    linear(M, b.a.data(), D, w.mlp2.fc1, e1, b.dhidden.data(), 4 * D, 0, 4 * D);
    linear(M, b.dhidden.data(), 4 * D, w.mlp2.fc2, store, h, D, 0, D);
  }
  final_layer(M, rowt, out);
}

// ---------------------------------------------------------------------------
// Sampling (MODEL.md sections 5 and 6)

namespace {

template <class V>
void record(std::vector<std::vector<float>>& dst, const V* src, std::size_t n) {
  dst.emplace_back(src, src + n);
}

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point& t) {
  const auto now = Clock::now();
  const double d = std::chrono::duration<double, std::milli>(now - t).count();
  t = now;
  return d;
}

}  // namespace

void Session::plan(const Scene& scene, const PlanOptions& opt, Plan& out) {
  const auto t0 = Clock::now();
  encode(scene, opt);
  denoise(opt, out);
  if (opt.profile) opt.profile->total = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void Session::encode(const Scene& scene, const PlanOptions& opt) {
  const Config& c = c_;
  Buffers& b = *b_;
  encoded_ = false;
  scene.validate(c);
  PhaseTimes* prof = opt.profile;
  auto t = Clock::now();
  normalise(scene);
  if (prof) prof->normalise = ms_since(t);
  run_encoder();
  if (prof) prof->encoder = ms_since(t);
  // Cross-attention keys and values of every decoder block: once per plan,
  // shared by every denoiser call of both branches.
  const int D = c.hidden_dim, Nc = c.context_tokens();
  for (std::size_t i = 0; i < w_.dit.size(); ++i) cross_kv(i);
  if (c.arch == Arch::dfp) {
    // The current chunk is the same clean token in every call of both branches.
    const int L = c.chunk_len, tok = c.token_dim();
    for (int p = 0; p < L; ++p) std::memcpy(b.px.data() + p * 4, b.cur.data(), 4 * sizeof(float));
    mlp(1, b.px.data(), tok, w_.preproj, b.hcur.data(), D, Epilogue{});
  }
  if (prof) prof->caches = ms_since(t);
  if (Trace* trace = opt.trace) {
    trace->C.assign(b.C.data(), b.C.data() + std::size_t(Nc) * D);
    trace->token_invalid = b.invalid;
    trace->r.assign(b.r.data(), b.r.data() + D);
  }
  encoded_ = true;
}

void Session::denoise(const PlanOptions& opt, Plan& out) {
  const Config& c = c_;
  Buffers& b = *b_;
  if (!encoded_) throw Error("denoise: no encoded scene (call encode() first; a failed encode() clears it)");
  const int steps = opt.steps.value_or(c.sampler.steps);
  if (steps < 1 || steps > max_steps_)
    throw Error("plan: steps = " + std::to_string(steps) + ": expected 1 .. " + std::to_string(max_steps_) +
                " (PlannerOptions::max_steps)");
  const float w = opt.cfg_weight.value_or(c.sampler.cfg_weight);
  const float beta = opt.history_anneal_beta.value_or(c.sampler.history_anneal_beta);
  const float sigma = opt.init_noise_std.value_or(c.sampler.init_noise_std);
  if (!std::isfinite(w) || !std::isfinite(beta) || !std::isfinite(sigma))
    throw Error("plan: cfg_weight, history_anneal_beta and init_noise_std must be finite");
  Trace* trace = opt.trace;
  PhaseTimes* prof = opt.profile;
  auto clock = Clock::now();
  if (prof) {
    prof->calls = 0;
    prof->solver = 0;
  }

  const int F = c.future_len;
  const int tok = c.token_dim();
  const bool dfp = c.arch == Arch::dfp;
  const int NH = dfp ? c.history_chunks() : 0, NF = dfp ? c.future_chunks() : 0, N = c.denoiser_tokens();
  const int L = c.chunk_len;
  const int srows = dfp ? 1 + NF : c.dp_agents();  // solver state rows
  const std::size_t ssize = std::size_t(srows) * tok;

  // Noise: the tape, or the seeded generator (one stream per use, so the
  // plan does not depend on which branches run).
  const NoiseTape* tape = opt.noise;
  if (tape) {
    auto need = [&](const std::vector<float>& v, std::size_t n, const char* name) {
      if (v.size() != n)
        throw Error(std::string("noise tape: '") + name + "' has " + std::to_string(v.size()) + " values, expected " +
                    std::to_string(n));
    };
    if (dfp) {
      need(tape->x_T, std::size_t(NF) * tok, "x_T");
      need(tape->eps_u, std::size_t(steps + 1) * NH * tok, "eps_u");
      need(tape->eps_g, std::size_t(steps + 1) * NH * tok, "eps_g");
    } else {
      need(tape->eps, std::size_t(c.dp_agents()) * F * 4, "eps");
    }
  }

  Schedule& sched = sched_;
  sched.reset(c.sampler.t_max, c.sampler.t_0, steps);
  if (trace) trace->eval_t.assign(sched.eval_t.begin(), sched.eval_t.end());

  // Every time of the known schedule, conditioned and modulated in one
  // batched pass: DFP table rows 0 = unguided history (t = 1), 1 = current
  // (t = 0), 2 + 2k = futures at call k, 3 + 2k = guided history t_k^beta;
  // DP row k = call k.
  double* times = b.times.data();
  if (!recompute_) {
    int n = 0;
    if (dfp) {
      times[n++] = 1.0;
      times[n++] = 0.0;
      for (int k = 0; k <= steps; ++k) {
        times[n++] = sched.eval_t[std::size_t(k)];
        times[n++] = std::pow(sched.eval_t[std::size_t(k)], double(beta));
      }
    } else {
      for (int k = 0; k <= steps; ++k) times[n++] = sched.eval_t[std::size_t(k)];
    }
    condition(n, times);
    modulation_tables(n);
    if (prof) prof->caches += ms_since(clock);
  }

  float* state = b.state.data();
  const float* cur = b.cur.data();
  // Initial state.
  if (dfp) {
    for (int p = 0; p < L; ++p) std::memcpy(state + p * 4, cur, 4 * sizeof(float));
    float* fut = state + tok;
    if (tape)
      std::memcpy(fut, tape->x_T.data(), sizeof(float) * std::size_t(NF) * tok);
    else
      gaussian(opt.seed, 0, std::size_t(NF) * tok, fut);
    for (std::size_t i = 0; i < std::size_t(NF) * tok; ++i) fut[i] *= sigma;
  } else {
    const int P = c.dp_agents();
    float* eps = b.noise_T.data();
    if (tape)
      std::memcpy(eps, tape->eps.data(), sizeof(float) * std::size_t(P) * F * 4);
    else
      gaussian(opt.seed, 0, std::size_t(P) * F * 4, eps);
    for (int p = 0; p < P; ++p) {
      float* row = state + std::size_t(p) * tok;
      std::memcpy(row, cur + p * 4, 4 * sizeof(float));
      for (int i = 0; i < F * 4; ++i) row[4 + i] = 0.5f * eps[std::size_t(p) * F * 4 + i];
    }
  }
  auto reset_current = [&]() {
    if (dfp) {
      for (int p = 0; p < L; ++p) std::memcpy(state + p * 4, cur, 4 * sizeof(float));
    } else {
      for (int p = 0; p < c.dp_agents(); ++p) std::memcpy(state + std::size_t(p) * tok, cur + p * 4, 4 * sizeof(float));
    }
  };

  const bool run_u = !dfp || w != 1.0f, run_g = dfp && w != 0.0f;
  float* x = b.dx.data();
  float* x0 = b.x0.data();  // fused x0 of the state rows
  float* prev[2] = {b.prev0.data(), b.prev1.data()};  // x0 at the last two grid points (prev[0] newest)
  double tprev[2] = {0, 0};
  int* rowt = b.rowt.data();
  double* rtimes = b.rtimes.data();  // per-row times (trace, recompute)

  for (int k = 0; k <= steps; ++k) {
    const double t = sched.eval_t[std::size_t(k)];
    if (trace) record(trace->state, state, ssize);
    if (dfp) {
      // Branch inputs: [history; current; futures] per branch.
      const int branches = int(run_u) + int(run_g);
      const std::size_t hsize = std::size_t(NH) * tok;
      float* eu = b.noise_u.data();
      float* eg = b.noise_g.data();
      if (tape) {
        std::memcpy(eu, tape->eps_u.data() + std::size_t(k) * hsize, sizeof(float) * hsize);
        std::memcpy(eg, tape->eps_g.data() + std::size_t(k) * hsize, sizeof(float) * hsize);
      } else {
        gaussian(opt.seed, 1 + 2 * std::uint64_t(k), hsize, eu);
        gaussian(opt.seed, 2 + 2 * std::uint64_t(k), hsize, eg);
      }
      const double th = std::pow(t, double(beta));
      const double ah = sched.alpha(th), sh = sched.sigma(th);
      int row = 0;
      for (int br = 0; br < 2; ++br) {
        if ((br == 0 && !run_u) || (br == 1 && !run_g)) continue;
        float* xb = x + std::size_t(row) * N * tok;
        double* tb = rtimes + row * N;
        int* rb = rowt + row * N;
        if (br == 0) {
          std::memcpy(xb, eu, sizeof(float) * hsize);
        } else {
          for (std::size_t i = 0; i < hsize; ++i) xb[i] = float(ah * double(b.hist.data()[i]) + sh * double(eg[i]));
        }
        std::memcpy(xb + hsize, state, sizeof(float) * ssize);
        for (int i = 0; i < NH; ++i) tb[i] = br == 0 ? 1.0 : th, rb[i] = br == 0 ? 0 : 3 + 2 * k;
        tb[NH] = 0.0, rb[NH] = 1;
        for (int i = NH + 1; i < N; ++i) tb[i] = t, rb[i] = 2 + 2 * k;
        ++row;
      }
      const int M = branches * N;
      if (prof) prof->solver += ms_since(clock);
      if (recompute_) {
        // Everything from scratch, row by row: the reference the caches
        // must equal bit for bit.
        for (std::size_t i = 0; i < w_.dit.size(); ++i) cross_kv(i);
        condition(M, rtimes);
        modulation_tables(M);
        for (int r = 0; r < M; ++r) rowt[r] = r;
      }
      denoise_dfp(branches, x, rowt, b.dout.data());
      if (prof) prof->denoiser[prof->calls++] = ms_since(clock);
      const float* ou = b.dout.data();
      const float* og = b.dout.data() + (run_u ? std::size_t(N) * tok : 0);
      float* fused = b.fused.data();
      const std::size_t all = std::size_t(N) * tok;
      if (run_u && run_g)
        for (std::size_t i = 0; i < all; ++i) fused[i] = ou[i] + w * (og[i] - ou[i]);
      else
        std::memcpy(fused, run_u ? ou : og, sizeof(float) * all);
      std::memcpy(x0, fused + hsize, sizeof(float) * ssize);
      if (trace) {
        if (run_u) {
          record(trace->u_X, x, all);
          trace->u_t.emplace_back(rtimes, rtimes + N);
          record(trace->u_out, ou, all);
        }
        if (run_g) {
          const std::size_t go = run_u ? all : 0;
          record(trace->g_X, x + go, all);
          trace->g_t.emplace_back(rtimes + (run_u ? N : 0), rtimes + (run_u ? 2 * N : N));
          record(trace->g_out, og, all);
        }
        record(trace->x0_fused, fused, all);
      }
    } else {
      std::memcpy(x, state, sizeof(float) * ssize);
      if (prof) prof->solver += ms_since(clock);
      int tidx = k;
      if (recompute_) {
        for (std::size_t i = 0; i < w_.dit.size(); ++i) cross_kv(i);
        condition(1, &t);
        modulation_tables(1);
        tidx = 0;
      }
      denoise_dp(x, tidx, x0);
      if (prof) prof->denoiser[prof->calls++] = ms_since(clock);
      if (trace) {
        record(trace->u_X, x, ssize);
        trace->u_t.push_back({float(t)});
        record(trace->u_out, x0, ssize);
        record(trace->x0_fused, x0, ssize);
      }
    }
    if (k == steps) break;

    // DPM-Solver++ (2M) update to grid point k + 1, coefficients in double.
    std::swap(prev[0], prev[1]);
    tprev[1] = tprev[0];
    std::memcpy(prev[0], x0, sizeof(float) * ssize);
    tprev[0] = sched.grid[std::size_t(k)];
    const int target = k + 1;
    int order = target == 1 ? 1 : 2;
    if (steps < 10) order = std::min(order, steps + 1 - target);
    sched.update(order, tprev[0], tprev[1], sched.grid[std::size_t(target)], prev[0], prev[1], state, ssize);
    reset_current();
  }
  if (prof) prof->solver += ms_since(clock);

  // Output: the final x0 (denoise-to-zero), stitched and de-normalised.
  out.ego.resize(std::size_t(F));
  out.ego_norm.resize(std::size_t(F) * 4);
  auto emit = [&](const float* pts, const Normalizer& s, std::vector<TrajectoryPoint>& dst, float* norm_out) {
    for (int i = 0; i < F; ++i) {
      const float* p = pts + std::size_t(i) * 4;
      if (norm_out) std::memcpy(norm_out + std::size_t(i) * 4, p, 4 * sizeof(float));
      TrajectoryPoint& q = dst[std::size_t(i)];
      q.t = 0.1f * float(i + 1);
      q.x = p[0] * s.std[0] + s.mean[0];
      q.y = p[1] * s.std[1] + s.mean[1];
      q.cos_h = p[2] * s.std[2] + s.mean[2];
      q.sin_h = p[3] * s.std[3] + s.mean[3];
      q.heading = std::atan2(q.sin_h, q.cos_h);
    }
  };
  if (dfp) {
    stitch(c, x0 + tok, b.stitched.data());
    emit(b.stitched.data(), c.state_normalizer[0], out.ego, out.ego_norm.data());
    out.neighbors.clear();
  } else {
    const int P = c.dp_agents();
    emit(x0 + 4, c.state_normalizer[0], out.ego, out.ego_norm.data());
    out.neighbors.resize(std::size_t(P - 1));
    for (int p = 1; p < P; ++p) {
      out.neighbors[std::size_t(p - 1)].resize(std::size_t(F));
      emit(x0 + std::size_t(p) * tok + 4, c.state_normalizer[std::size_t(p)], out.neighbors[std::size_t(p - 1)],
           nullptr);
    }
  }
  if (prof) prof->stitch = ms_since(clock);
}

}  // namespace dfp
