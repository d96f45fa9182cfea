// Storage of the runtime: 64-byte aligned floats (AlignedFloats), and the
// Arena that holds every buffer of a planner session in one allocation,
// sized at construction for the worst case (every slot valid), so that
// plan() itself allocates nothing. Internal to the runtime (not installed).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace dfp {

// 64-byte aligned, zeroed float storage. A failed allocation is a
// dfp::Error naming `what` and the bytes it needed.
class AlignedFloats {
 public:
  AlignedFloats() = default;
  explicit AlignedFloats(std::size_t n, const char* what = "buffer");
  AlignedFloats(AlignedFloats&& o) noexcept : p_(o.p_), n_(o.n_) { o.p_ = nullptr, o.n_ = 0; }
  AlignedFloats& operator=(AlignedFloats&& o) noexcept;
  ~AlignedFloats();
  float* data() { return p_; }
  const float* data() const { return p_; }
  std::size_t size() const { return n_; }

 private:
  float* p_ = nullptr;
  std::size_t n_ = 0;
};

// `members` buffers of `floats` each and the array of their pointers (the
// per-member scratch a block's call takes), outside an arena: tests and
// benchmarks.
struct PerMember {
  std::vector<AlignedFloats> bufs;
  std::vector<float*> ptrs;
  PerMember(int members, std::size_t floats) {
    for (int i = 0; i < members; ++i) bufs.emplace_back(floats, "per-member scratch");
    for (auto& b : bufs) ptrs.push_back(b.data());
  }
};

// A slice of an Arena.
struct Buf {
  float* p = nullptr;
  std::size_t n = 0;
  float* data() const { return p; }
  std::size_t size() const { return n; }
};

// Buffers are reserved by name and size, then made in one allocation by
// commit(), each 64-byte aligned and zeroed. A reserved Buf must stay where
// it is until commit() (it is patched in place).
class Arena {
 public:
  void reserve(Buf& b, std::size_t floats, const char* what);
  // The bytes commit() will allocate for the reservations so far (checked
  // for overflow: an error naming the buffer), before anything is allocated.
  std::size_t planned_bytes(const std::string& owner) const;
  // The `count` largest reservations, "'what' N bytes, ...", for messages.
  std::string largest(int count) const;
  // One allocation for every reservation. A failure names the owner, the
  // total and the largest reservations.
  void commit(const std::string& owner);
  std::size_t bytes() const { return storage_.size() * sizeof(float); }

 private:
  struct Want {
    Buf* b;
    std::size_t floats;
    const char* what;
  };
  std::vector<Want> wants_;
  AlignedFloats storage_;
};

}  // namespace dfp
