// The linear sites of the blocks (runtime/blocks/sites.inc) as an enum, and
// their properties as constexpr tables.
#pragma once

#include "kernels/kernels.h"

namespace dfp::blocks {

enum class Site : int {
#define DFP_SITE(name, a_side, act, store, b) name,
#include "runtime/blocks/sites.inc"
#undef DFP_SITE
};

inline constexpr int kSiteCount = 0
#define DFP_SITE(name, a_side, act, store, b) +1
#include "runtime/blocks/sites.inc"
#undef DFP_SITE
    ;

using kernels::ASide;
using kernels::Store;
enum class BSide : int { panels, tokens };

struct SiteInfo {
  const char* name;
  ASide a_side;
  kernels::Act act;
  Store store;
  BSide b;
};

inline constexpr SiteInfo kSites[kSiteCount] = {
#define DFP_SITE(name, a_side, act, store, b) \
  {#name, ASide::a_side, kernels::Act::act, Store::store, BSide::b},
#include "runtime/blocks/sites.inc"
#undef DFP_SITE
};

constexpr const SiteInfo& site_info(Site s) { return kSites[int(s)]; }

}  // namespace dfp::blocks
