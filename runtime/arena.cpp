#include "runtime/arena.h"

#include <cstdlib>
#include <cstring>
#include <limits>

#include "model/io/error.h"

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

void Arena::commit(const std::string& owner) {
  constexpr std::size_t kAlign = 16;  // floats: 64 bytes
  const std::size_t cap = std::numeric_limits<std::size_t>::max() / sizeof(float) / 2;
  std::size_t total = 0;
  const Want* largest = nullptr;
  for (const Want& w : wants_) {
    if (w.floats > cap || total > cap - w.floats - kAlign)
      throw Error(owner + ": buffer '" + w.what + "' of " + std::to_string(w.floats) +
                  " floats makes the arena's size overflow");
    total += (w.floats + kAlign - 1) / kAlign * kAlign;
    if (!largest || w.floats > largest->floats) largest = &w;
  }
  try {
    storage_ = AlignedFloats(total, "arena");
  } catch (const Error&) {
    throw Error(owner + ": cannot allocate the session arena of " + std::to_string(total * sizeof(float)) +
                " bytes (largest buffer '" + std::string(largest ? largest->what : "") + "': " +
                std::to_string(largest ? largest->floats * sizeof(float) : 0) + " bytes)");
  }
  float* p = storage_.data();
  for (const Want& w : wants_) {
    *w.b = Buf{p, w.floats};
    p += (w.floats + kAlign - 1) / kAlign * kAlign;
  }
  wants_.clear();
}

}  // namespace dfp
