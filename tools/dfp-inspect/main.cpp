// dfp-inspect: what a model file holds — architecture, sizes, schema version,
// sampler defaults, every tensor, the graph, and the kernel path it takes.
#include <cstdio>
#include <iostream>

#include "kernels/bf16.h"
#include "kernels/f16.h"
#include "model/config.h"
#include "model/format.h"
#include "model/io/tensor.h"
#include "runtime/core/kernel_registry.h"
#include "model/model_file.h"

int main(int argc, char** argv) {
  if (argc != 2 || std::string(argv[1]) == "--help") {
    std::cerr << "usage: dfp-inspect model.dfp\n";
    return argc == 2 ? 0 : 2;
  }
  try {
    auto f = dfp::ModelFile::open(argv[1]);
    const dfp::Config& c = f->config();
    std::printf("file            %s (%zu bytes)\n", argv[1], f->file_size());
    std::printf("schema version  %u (this runtime reads up to %u)\n", f->schema_version(), dfp::kSchemaVersion);
    std::printf("producer        %s\n", f->producer().c_str());
    std::printf("weights xxh3    0x%016llx (verified at load)\n", static_cast<unsigned long long>(f->weights_xxh3()));
    std::printf("architecture    %s\n", dfp::arch_name(c.arch));
    std::printf("signature       %s\n", c.signature().c_str());
    std::string paths, generator;
    const dfp::gen::Registry reg = dfp::gen::registry();
    const dfp::Precision prec = f->precision();
    for (int i = 0; i < reg.count; ++i) {
      if (c.signature() != reg.sets[i]->signature) continue;
      // A bf16 model runs the avx512bf16 set (with AVX512-BF16), an fp32 one the others.
      if (prec.any_bf16() != (std::string(reg.sets[i]->isa) == "avx512bf16")) continue;
      paths += std::string(paths.empty() ? "" : ", ") + reg.sets[i]->isa;
      generator = reg.sets[i]->generator;
    }
    if (prec.any_reduced()) {
      std::printf("precision       %s (encoder %s, decoder %s; a bf16 or fp16 part's linear layers: weights and GEMM inputs in that type, fp32 sums; everything else fp32)\n",
                  dfp::precision_name(prec).c_str(), dfp::weight_type_name(prec.encoder), dfp::weight_type_name(prec.decoder));
      if (prec.any_bf16()) {
        const dfp::kernels::Bf16Path p = dfp::kernels::bf16_path();
        std::printf("bf16 GEMMs      %s\n",
                    p == dfp::kernels::Bf16Path::avx512bf16 ? "avx512bf16 on this CPU (with the avx512 path)"
                    : p == dfp::kernels::Bf16Path::bfdot    ? "bfdot on this CPU (FEAT_BF16, with the neon path; the generic kernel set)"
                                                            : "emulated here: a planner needs the emulated fallback asked for (DFP_BF16=emulate), which runs the generic kernel set");
      }
      if (prec.any_f16()) {
        std::printf("fp16 GEMMs      %s (an fp16 model runs the generic kernel set)\n",
                    dfp::kernels::f16_path() == dfp::kernels::F16Path::fmlal
                        ? "fmlal on this CPU (FEAT_FHM, with the neon path)"
                        : "emulated here: a planner needs the emulated fallback asked for (DFP_FP16=emulate)");
        paths.clear();  // the generated sets are fp32 and avx512bf16 only
      }
    } else {
      std::printf("precision       fp32\n");
    }
    if (!paths.empty())
      std::printf("kernels         generated (%s) for %s; the generic set on other paths\n", generator.c_str(),
                  paths.c_str());
    else
      std::printf("kernels         generic (no generated kernels for this signature and precision in this build)\n");
    if (c.arch == dfp::Arch::fp) {
      const auto ag = agent_mixer(c), ln = lane_mixer(c), rt = route_mixer(c);
      std::printf("sizes           D %d, E %d, heads %d (dh %d), depth %d\n", c.hidden_dim, c.encoder_dim, c.num_heads,
                  c.hidden_dim / c.num_heads, c.decoder_depth);
      std::printf("                agents %d x %d steps, static %d, lanes %d x %d, route %d x %d, future %d\n",
                  c.agent_num, c.time_len, c.static_objects_num, c.lane_num, c.lane_len, c.route_num, c.route_len,
                  c.future_len);
      std::printf("                mixers: agents %d x (%d tokens, %d channels), lanes %d x (%d, %d), route %d, %d\n",
                  ag.depth, ag.tokens, ag.channels, ln.depth, ln.tokens, ln.channels, rt.tokens, rt.channels);
      std::printf("                chunks K %d of L %d, overlap O %d -> N = %d + %d = %d tokens\n", c.fp_chunks(),
                  c.action_len, c.action_overlap, c.context_tokens(), c.fp_chunks(), c.fp_tokens());
      std::printf("context tokens  %d\n", c.context_tokens());
      const dfp::SamplerDefaults& s = c.sampler;
      std::printf("sampler         %s x %d steps, cfg %s drop (cfg_neighbor_num %d), w %g, temperature %g, assembly %s\n",
                  s.ode_method == dfp::OdeMethod::midpoint ? "midpoint" : "euler", s.steps,
                  s.cfg_drop == dfp::CfgDrop::neighbors ? "neighbors" : "lanes", s.cfg_neighbor_num,
                  double(s.cfg_weight), double(s.init_noise_std), s.assembly == dfp::Assembly::average ? "average" : "linear");
      std::printf("observations    %s\n", s.obs_normalized ? "normalised (upstream 5e8a46e and later)"
                                                          : "raw (a checkpoint trained before upstream 5e8a46e)");
    } else {
      std::printf("sizes           D %d, heads %d, encoder depth %d, decoder depth %d\n", c.hidden_dim, c.num_heads,
                  c.encoder_depth, c.decoder_depth);
      std::printf("                agents %d x %d steps, static %d, lanes %d x %d, route %d x %d, future %d\n",
                  c.agent_num, c.time_len, c.static_objects_num, c.lane_num, c.lane_len, c.route_num, c.route_len,
                  c.future_len);
      if (c.arch == dfp::Arch::dfp)
        std::printf("                history %d, chunk %d, stride %d -> N_H %d + 1 + N_F %d = %d tokens\n",
                    c.history_len, c.chunk_len, c.chunk_stride, c.history_chunks(), c.future_chunks(), c.dfp_tokens());
      else
        std::printf("                predicted neighbours %d -> P = %d tokens\n", c.predicted_neighbor_num, c.dp_agents());
      std::printf("context tokens  %d\n", c.context_tokens());
      std::printf("sampler         steps %d, w %g, beta %g, sigma_init %g, t_0 %g, t_T %g\n", c.sampler.steps,
                  double(c.sampler.cfg_weight), double(c.sampler.history_anneal_beta), double(c.sampler.init_noise_std),
                  c.sampler.t_0, c.sampler.t_max);
    }
    std::printf("every size     ");
    for (const dfp::SizeField& sf : dfp::size_fields())
      if (sf.used_by(c.arch)) std::printf(" %s=%d", sf.name, c.*sf.member);
    std::printf("\n");
    std::size_t total = 0, params = 0;
    std::printf("\ntensors (%zu)\n", f->tensors().size());
    for (const auto& t : f->tensors()) {
      std::printf("  %-72s %-14s %s %10zu B\n", t.name.c_str(), dfp::io::shape_str(t.shape).c_str(), t.dtype, t.bytes);
      total += t.bytes;
      params += t.bytes / (t.data ? 4 : 2);
    }
    std::printf("  total %zu parameters, %zu bytes\n", params, total);
    std::printf("\ngraph (%zu blocks)\n", f->graph().size());
    for (const auto& b : f->graph()) {
      std::printf("  %-28s %-16s %-18s tokens %-5d width %-5d hidden %-5d out %-5d", b.name.c_str(),
                  dfp::stage_name(b.stage), dfp::block_kind_name(b.kind), b.tokens, b.width, b.hidden, b.out);
      if (b.heads) std::printf(" heads %d", b.heads);
      std::printf("\n    ");
      for (std::size_t i = 0; i < b.ops.size(); ++i) {
        const auto& op = b.ops[i];
        std::printf("%s%s", i ? " -> " : "", dfp::op_kind_name(op.kind));
        if (!op.param.empty()) std::printf("(%s)", op.param.c_str());
      }
      std::printf("\n");
      // The tensors each op reads (under the block's prefix), from which the
      // tensor list above is walked.
      for (const auto& op : b.ops) {
        if (op.tensors.empty()) continue;
        std::printf("      %s reads", dfp::op_kind_name(op.kind));
        for (const auto& t : op.tensors) std::printf(" %s %s", t.name.c_str(), dfp::io::shape_str(t.shape).c_str());
        std::printf("\n");
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "dfp-inspect: " << e.what() << "\n";
    return 1;
  }
}
