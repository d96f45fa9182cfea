// One team of threads for the whole life of a planner: created at load,
// optionally pinned, woken at the start of a plan, spinning between ops
// inside it and asleep outside it. The calling thread is member 0; there is
// no fork/join per op and no thread creation or allocation after start-up.
//
// Work is split by the caller of run(): an op divides its output columns,
// heads, rows or items into contiguous slices (split()), never a reduction,
// so any thread count gives the same bits. Each slice is claimed by whichever
// member gets to it first, the caller included: a member that was preempted
// (a shared machine) costs its slice's time, not a scheduler time slice per op.
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <memory>
#include <thread>
#include <vector>

#include <pthread.h>
#include <sched.h>

namespace dfp {

class Team {
 public:
  // How long a worker spins for the next op before it sleeps in the kernel
  // (a futex) unless told otherwise: it spans the gaps between the ops of one
  // plan and costs an idle planner this much CPU per plan of each worker
  // (bench/RESULTS.md, "Idle planner").
  static constexpr int kDefaultSpinUs = 50;

  // cores: CPU of each member, -1 = not pinned; member 0 is the constructing
  // thread, whose affinity is saved before it is pinned and restored by the
  // destructor when that runs on the same thread. Empty = no member pinned;
  // then the workers may use every CPU the process started with. spin_us:
  // see kDefaultSpinUs (0 = sleep at once). Throws dfp::Error when a CPU
  // cannot be used, leaving every thread's affinity as it was.
  Team(int threads, const std::vector<int>& cores, int spin_us = kDefaultSpinUs);
  ~Team();
  Team(const Team&) = delete;
  Team& operator=(const Team&) = delete;

  int size() const { return n_; }
  const std::vector<int>& cores() const { return cores_; }
  // Slices member `member` has run since construction (a test's proof that
  // a member did work). Each member counts its own, on its own cache line.
  std::uint64_t slices_run(int member) const {
    return member >= 0 && member < n_ ? slices_[std::size_t(member)].n.load(std::memory_order_relaxed) : 0;
  }

  // f(begin, end, member) over [0, n) in size() * per_member slices
  // aligned to `align` (fewer when there are fewer aligned chunks); `member`
  // (0 .. size() - 1) is the team member running the slice and indexes
  // per-member scratch. More than one slice per member lets a member that
  // finishes early take slices from one that was preempted (a shared
  // machine): for long loops of equal items (the encoder's), not for ops
  // whose slices each redo a shared prologue. Runs on the caller alone when
  // `work` (multiply-adds) is too small to repay a hand-off.
  //
  // An exception thrown by f on any member reaches the caller of split(),
  // after every member has left the job (the slices not yet started are
  // skipped); the team is then ready for the next job.
  template <class F>
  void split(int n, int align, long work, F&& f, int per_member = 1) {
    const int chunks = (n + align - 1) / align, want = n_ * (per_member > 1 ? per_member : 1);
    int nth = (work < kMinParallelWork || chunks < 2 || n_ < 2) ? 1 : (want < chunks ? want : chunks);
    if (nth <= 1) {
      f(0, n, 0);
      count(0);
      return;
    }
    struct Ctx {
      F* f;
      int n, align, chunks, nth;
    } ctx{&f, n, align, chunks, nth};
    run(nth, &ctx, [](void* p, int i, int member) {
      auto& c = *static_cast<Ctx*>(p);
      const int b = std::min(c.n, c.chunks * i / c.nth * c.align);
      const int e = std::min(c.n, c.chunks * (i + 1) / c.nth * c.align);
      if (b < e) (*c.f)(b, e, member);
    });
  }

  // Below this many multiply-adds an op runs on one thread.
  static constexpr long kMinParallelWork = 1L << 14;

 private:
  using Fn = void (*)(void*, int slice, int member);
  void run(int nth, void* ctx, Fn fn);
  void worker(int member);
  void stop_workers();
  // Claims the next slice of job `epoch`; -1 when none is left or the job is over.
  int claim(std::uint32_t epoch);
  // Runs claimed slice k on `member` (catching what it throws) and marks it done.
  void run_slice(Fn fn, void* ctx, int k, int member);
  void count(int member) {
    auto& c = slices_[std::size_t(member)].n;
    c.store(c.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);  // one writer per counter
  }

  struct alignas(64) Counter {
    std::atomic<std::uint64_t> n{0};
  };

  int n_;
  int spin_us_;
  std::vector<int> cores_;
  std::vector<std::thread> threads_;
  std::unique_ptr<Counter[]> slices_;
  // Member 0's affinity before the team pinned it (when it did).
  bool caller_pinned_ = false;
  pthread_t caller_{};
  cpu_set_t caller_cpus_{};
  // The job being run. ctx_/fn_ are written before the job is published and
  // read only by a member holding a claimed, unfinished slice of it.
  void* ctx_ = nullptr;
  Fn fn_ = nullptr;
  std::uint32_t serial_ = 0;                              // epoch of the last job (caller only)
  alignas(64) std::atomic<std::uint64_t> state_{0};        // epoch << 32 | slices << 16 | next slice
  alignas(64) std::atomic<std::uint32_t> epoch_{0};        // what sleeping workers wait on
  alignas(64) std::atomic<int> done_{0};                   // finished slices of the job
  std::atomic<bool> failed_{false};                        // a slice of the job threw
  std::exception_ptr error_;                               // its exception (written by the first thrower)
  std::atomic<bool> stop_{false};
};

// The CPUs this process may run on, in order (its affinity when the library
// was loaded, before any planner pinned a thread).
std::vector<int> allowed_cpus();

}  // namespace dfp
