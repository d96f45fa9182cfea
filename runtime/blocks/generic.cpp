// The generic kernel set: every block of runtime/blocks/ on the generic
// policy (run-time sizes, dispatched kernels), for any model.
#include "runtime/blocks/generic.h"

#include <cmath>

#include "model/config.h"

#include "runtime/blocks/dit.h"
#include "runtime/blocks/fusion.h"
#include "runtime/blocks/mixer.h"
#include "runtime/blocks/mmdit.h"

namespace dfp::blocks {

Dims dims_of(const Config& c) {
  Dims d;
  d.D = c.hidden_dim;
  d.heads = c.num_heads;
  d.dh = c.hidden_dim / c.num_heads;
  d.context = c.context_tokens();
  d.tokens = c.denoiser_tokens();
  d.token_dim = c.token_dim();
  d.scale = float(1.0 / std::sqrt(double(d.dh)));
  d.dp = c.arch == Arch::dp;
  return d;
}

int MixerSizes::scratch() const {
  return (steps + (steps > tokens ? steps : tokens) + 2 * tokens) * channels;
}

namespace {

void mixer(const MixerCall& c) { mixer_items(GenericMixer(*c.sizes), c); }
void fusion(const FusionCall& c) { fusion_block(GenericModel(*c.dims), c); }
void dit(const DitCall& c) {
  if (c.dims->dp) {
    dp_dit_block<GenericModel, 0>(GenericModel(*c.dims), c);
  } else {
    dfp_dit_block<GenericModel, 0>(GenericModel(*c.dims), c);
  }
}
void final(const FinalCall& c) { final_layer<GenericModel, 0>(GenericModel(*c.dims), c); }
void pre(const PreprojCall& c) { preproj(GenericKernels{}, c); }
void mmdit(const MmditCall* c, int nb) { mmdit_block(GenericModel(*c[0].dims), c, nb); }
void tail(const FpTailCall* c, int nb) { fp_tail(GenericModel(*c[0].dims), c, nb); }

}  // namespace

const KernelSet& generic_set() {
  static const KernelSet s{"", "generic", "", mixer, mixer, mixer, fusion, dit, final, pre, mmdit, tail, nullptr, 0};
  return s;
}

}  // namespace dfp::blocks
