#include "runtime/core/arena.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <dfp/error.h>

namespace dfp {

AlignedFloats::AlignedFloats(std::size_t n, const char* what) : n_(n) {
  if (n > (std::numeric_limits<std::size_t>::max() - 63) / sizeof(float))
    throw Error(std::string("out of memory: ") + what + " needs " + std::to_string(n) + " floats (size overflows)");
  const std::size_t bytes = (n * sizeof(float) + 63) / 64 * 64;
  p_ = static_cast<float*>(std::aligned_alloc(64, bytes ? bytes : 64));
  if (!p_) throw Error(std::string("out of memory: ") + what + " needs " + std::to_string(bytes) + " bytes");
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

void Arena::reserve(Buf& b, std::size_t floats, const char* what) { wants_.push_back({&b, floats, what}); }

namespace {
constexpr std::size_t kAlign = 16;  // floats: 64 bytes
}

std::size_t Arena::planned_bytes(const std::string& owner) const {
  const std::size_t cap = std::numeric_limits<std::size_t>::max() / sizeof(float) / 2;
  std::size_t total = 0;
  for (const Want& w : wants_) {
    if (w.floats > cap || total > cap - w.floats - kAlign)
      throw Error(owner + ": buffer '" + w.what + "' of " + std::to_string(w.floats) +
                  " floats makes the arena's size overflow");
    total += (w.floats + kAlign - 1) / kAlign * kAlign;
  }
  return total * sizeof(float);
}

std::string Arena::largest(int count) const {
  std::vector<const Want*> order;
  for (const Want& w : wants_) order.push_back(&w);
  std::stable_sort(order.begin(), order.end(), [](const Want* a, const Want* b) { return a->floats > b->floats; });
  std::string s;
  for (int i = 0; i < count && std::size_t(i) < order.size(); ++i)
    s += std::string(i ? ", '" : "'") + order[std::size_t(i)]->what + "' " +
         std::to_string(order[std::size_t(i)]->floats * sizeof(float)) + " bytes";
  return s;
}

void Arena::commit(const std::string& owner) {
  const std::size_t bytes = planned_bytes(owner);
  try {
    storage_ = AlignedFloats(bytes / sizeof(float), "arena");
  } catch (const Error&) {
    throw Error(owner + ": cannot allocate its buffers, " + std::to_string(bytes) +
                " bytes in one arena (out of memory; the largest: " + largest(3) + ")");
  }
  float* p = storage_.data();
  for (const Want& w : wants_) {
    *w.b = Buf{p, w.floats};
    p += (w.floats + kAlign - 1) / kAlign * kAlign;
  }
  wants_.clear();
}

}  // namespace dfp
