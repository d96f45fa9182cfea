// The latency phases of one plan, in the order a plan runs them: the one
// list that PhaseTimes (include/dfp/planner.h), dfp-bench's recorder, reports,
// tables and pictures, and dfp-batch's records expand. Adding a phase is one
// line here plus the line of the planner that times it
// (docs/benchmarking.md, "Adding a phase").
//
//   DFP_PLAN_PHASE(name, "what")  one time per plan:  PhaseTimes::name (double)
//   DFP_CALL_PHASE(name, "what")  one time per denoiser call: PhaseTimes::name[calls];
//                                 reports add "<name>_sum", the sum per plan
//
// The includer defines both macros; this file undefines them. Times are
// milliseconds. (dfp-bench also reports "plan", the wall time of
// Planner::plan as the caller sees it, ahead of these.)
DFP_PLAN_PHASE(normalise, "scene validation and normalisation")
DFP_PLAN_PHASE(encoder, "the scene encoder and the route encoder (C and r)")
DFP_PLAN_PHASE(caches, "per-plan caches: cross-attention K/V of every decoder block, time embeddings, modulations")
DFP_CALL_PHASE(denoiser, "one denoiser call (every active CFG branch in one batch)")
DFP_PLAN_PHASE(guidance, "the guidances after every denoiser call: the prediction de-normalised, their calls, their deltas added (0 without guidance)")
DFP_PLAN_PHASE(solver, "the DPM-Solver++ updates")
DFP_PLAN_PHASE(stitch, "stitching the chunks and de-normalising")
#undef DFP_PLAN_PHASE
#undef DFP_CALL_PHASE
