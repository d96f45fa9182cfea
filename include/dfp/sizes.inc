// The model's sizes, written once: an X-macro list (MODEL.md section 1) that
// is also the limits table of every size (docs/reliability.md, "Limits").
//
//   DFP_SIZE(name, default, min, max, arch, sig, sig_add)
//     name      the Config member, the args.json key, the field of the model
//               file's Sizes table, dfp-export's --<name> flag and
//               dfp-codegen's sizes= key
//     default   Config's default (DP's published configuration; DFP's chunks)
//     min, max  the limits every reader enforces (Config::validate)
//     arch      all, dfp, dp, fp or dfp_dp: the architecture(s) that use it
//               (fp: Flow Planner, FLOW_PLANNER.md; dfp_dp: DFP and DP).
//               args.json must give an `all` or `dfp_dp` size, and a `dp`
//               one for DP; a `dfp` one is optional (the default;
//               chunk_stride defaults to chunk_len). args.json and
//               dfp-export give a DFP model 0 for a dp size. A Flow Planner
//               model's sizes come from its .hydra/config.yaml
//               (model/fp_config.h); the sizes it does not use keep
//               their defaults.
//     sig       what precedes the value in Config::signature(), which prints
//               the sizes of the model's architecture, value + sig_add
//
//   DFP_SIZE_PRODUCT(a, b, max, what)
//     a * b <= max: the sizes the planner's buffers scale with together.
//
// Append new sizes at the end: the model file's Sizes table is generated
// from this list in this order (schema/CMakeLists.txt), and FlatBuffers
// fields are only ever added at the end. Everything else follows from the
// one line; tests/model/test_sizes.cpp checks each reader and writer for
// every entry.
#ifndef DFP_SIZE
#define DFP_SIZE(name, dflt, min, max, arch, sig, sig_add)
#endif
#ifndef DFP_SIZE_PRODUCT
#define DFP_SIZE_PRODUCT(a, b, max, what)
#endif

DFP_SIZE(hidden_dim,             192, 1, 4096, all, "-D", 0)
DFP_SIZE(num_heads,                6, 1,  256, all, "-H", 0)
DFP_SIZE(encoder_depth,            3, 1,   64, dfp_dp, "-E", 0)
DFP_SIZE(decoder_depth,            3, 1,   64, all, "-L", 0)
DFP_SIZE(agent_num,               32, 1, 1024, all, "-A", 0)
DFP_SIZE(time_len,                21, 1, 1024, all, "x",  0)
DFP_SIZE(static_objects_num,       5, 0, 1024, all, "-S", 0)
DFP_SIZE(lane_num,                70, 1, 1024, all, "-M", 0)
DFP_SIZE(lane_len,                20, 1, 1024, all, "x",  0)
DFP_SIZE(route_num,               25, 1, 1024, all, "-R", 0)
DFP_SIZE(route_len,               20, 1, 1024, all, "x",  0)
DFP_SIZE(future_len,              80, 1, 4096, all, "-F", 0)
DFP_SIZE(history_len,             20, 0, 1024, dfp, "-h", 0)
DFP_SIZE(chunk_len,               20, 1, 4096, dfp, "-c", 0)
DFP_SIZE(chunk_stride,            20, 1, 4096, dfp, "-s", 0)
DFP_SIZE(predicted_neighbor_num,  10, 0, 1024, dp,  "-P", 1)  // the signature shows P = 1 + this
// Flow Planner (FLOW_PLANNER.md section 1): the encoder width E, each mixer
// encoder's depth and widths, the action chunks.
DFP_SIZE(encoder_dim,            192, 1, 4096, fp,  "-e", 0)
DFP_SIZE(agent_mixer_depth,        3, 1,   64, fp,  "-ma", 0)
DFP_SIZE(agent_mixer_tokens,      64, 1, 4096, fp,  "x",  0)
DFP_SIZE(agent_mixer_channels,   128, 1, 4096, fp,  "x",  0)
DFP_SIZE(lane_mixer_depth,         3, 1,   64, fp,  "-ml", 0)
DFP_SIZE(lane_mixer_tokens,       64, 1, 4096, fp,  "x",  0)
DFP_SIZE(lane_mixer_channels,    128, 1, 4096, fp,  "x",  0)
DFP_SIZE(route_mixer_tokens,      32, 1, 4096, fp,  "-mr", 0)
DFP_SIZE(route_mixer_channels,    64, 1, 4096, fp,  "x",  0)
DFP_SIZE(action_len,              20, 1, 4096, fp,  "-a", 0)
DFP_SIZE(action_overlap,          10, 0, 4095, fp,  "-o", 0)

DFP_SIZE_PRODUCT(agent_num, time_len,  65536, "agent steps")
DFP_SIZE_PRODUCT(lane_num,  lane_len,  65536, "lane points")
DFP_SIZE_PRODUCT(route_num, route_len, 65536, "route points")

#undef DFP_SIZE
#undef DFP_SIZE_PRODUCT
