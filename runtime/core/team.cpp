#include "runtime/core/team.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <string>

#include <dfp/error.h>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define DFP_PAUSE() _mm_pause()
#else
#define DFP_PAUSE() std::atomic_signal_fence(std::memory_order_seq_cst)
#endif

namespace dfp {

namespace {

// How long the caller spins for the others to finish an op before it yields.
constexpr int kWaitSpins = 1 << 12;
// A spinning worker reads the clock once per this many PAUSEs (a vDSO call,
// tens of nanoseconds: small against 16 PAUSEs, fine against a 50 us bound).
constexpr int kPausesPerClockRead = 16;

cpu_set_t cpu_set_of(const std::vector<int>& cpus) {
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int c : cpus) CPU_SET(c, &set);
  return set;
}

void pin(pthread_t t, int cpu) {
  const cpu_set_t set = cpu_set_of({cpu});
  const int rc = pthread_setaffinity_np(t, sizeof(set), &set);
  if (rc != 0) throw Error("cannot pin a planner thread to CPU " + std::to_string(cpu) + ": " + std::strerror(rc));
}

// An unpinned worker may run on any CPU the process was started with: a new
// thread inherits its creator's affinity, and the creator may be a thread an
// earlier planner or the application pinned to one CPU (then both members
// would share it). Best effort: pinning was not asked for, so a CPU set the
// kernel refuses (CPUs taken away since start-up) leaves the inherited affinity.
void unpin(pthread_t t, const std::vector<int>& cpus) {
  if (cpus.empty()) return;
  const cpu_set_t set = cpu_set_of(cpus);
  (void)pthread_setaffinity_np(t, sizeof(set), &set);
}

std::vector<int> cpus_of_calling_thread() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return cpus;
  for (int i = 0; i < CPU_SETSIZE; ++i)
    if (CPU_ISSET(i, &set)) cpus.push_back(i);
  return cpus;
}

// Captured when the library is loaded, before any planner pinned a thread.
const std::vector<int> kStartupCpus = cpus_of_calling_thread();

}  // namespace

std::vector<int> allowed_cpus() { return kStartupCpus.empty() ? cpus_of_calling_thread() : kStartupCpus; }

Team::Team(int threads, const std::vector<int>& cores, int spin_us)
    : n_(std::max(1, threads)), spin_us_(std::max(0, spin_us)), cores_(cores), slices_(new Counter[std::size_t(n_)]) {
  if (!cores_.empty() && int(cores_.size()) != n_)
    throw Error("planner: " + std::to_string(cores_.size()) + " cores given for " + std::to_string(n_) + " threads");
  for (int c : cores_)
    if (c < -1 || c >= CPU_SETSIZE)
      throw Error("planner: core " + std::to_string(c) + ", expected a CPU number 0 .. " +
                  std::to_string(CPU_SETSIZE - 1) + " (or -1: not pinned)");
  if (!cores_.empty() && cores_[0] >= 0) {
    caller_ = pthread_self();
    CPU_ZERO(&caller_cpus_);
    const int rc = pthread_getaffinity_np(caller_, sizeof(caller_cpus_), &caller_cpus_);
    if (rc != 0) throw Error(std::string("cannot read the calling thread's CPU affinity: ") + std::strerror(rc));
    pin(caller_, cores_[0]);
    caller_pinned_ = true;
  }
  threads_.reserve(std::size_t(n_ - 1));
  try {
    for (int i = 1; i < n_; ++i) {
      threads_.emplace_back([this, i] { worker(i); });
      if (!cores_.empty() && cores_[std::size_t(i)] >= 0) {
        pin(threads_.back().native_handle(), cores_[std::size_t(i)]);
      } else {
        unpin(threads_.back().native_handle(), allowed_cpus());
      }
    }
  } catch (...) {
    stop_workers();  // a joinable std::thread left behind would terminate the process
    if (caller_pinned_) pthread_setaffinity_np(caller_, sizeof(caller_cpus_), &caller_cpus_);
    throw;
  }
}

Team::~Team() {
  stop_workers();
  // Another thread's affinity is left alone: the constructing thread may have
  // ended, and its handle would then name nothing (or another thread).
  if (caller_pinned_ && pthread_equal(caller_, pthread_self()))
    pthread_setaffinity_np(caller_, sizeof(caller_cpus_), &caller_cpus_);
}

void Team::stop_workers() {
  stop_.store(true, std::memory_order_release);
  epoch_.store(++serial_, std::memory_order_release);
  epoch_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
}

int Team::claim(std::uint32_t epoch) {
  std::uint64_t s = state_.load(std::memory_order_acquire);
  for (;;) {
    if (std::uint32_t(s >> 32) != epoch) return -1;
    const int slices = int((s >> 16) & 0xffff), next = int(s & 0xffff);
    if (next >= slices) return -1;
    if (state_.compare_exchange_weak(s, s + 1, std::memory_order_acq_rel, std::memory_order_acquire)) return next;
  }
}

void Team::run_slice(Fn fn, void* ctx, int k, int member) {
  if (!failed_.load(std::memory_order_relaxed)) {
    try {
      fn(ctx, k, member);
      count(member);
    } catch (...) {
      // The first exception is kept; the caller reads it after done_ says
      // every slice is over (the release below orders this write before).
      if (!failed_.exchange(true, std::memory_order_relaxed)) error_ = std::current_exception();
    }
  }
  done_.fetch_add(1, std::memory_order_acq_rel);
}

void Team::run(int nth, void* ctx, Fn fn) {
  ctx_ = ctx;
  fn_ = fn;
  const std::uint32_t e = ++serial_;
  done_.store(0, std::memory_order_relaxed);
  state_.store(std::uint64_t(e) << 32 | std::uint64_t(nth) << 16, std::memory_order_release);
  epoch_.store(e, std::memory_order_release);
  // Wakes workers that fell asleep; no system call when none waits.
  epoch_.notify_all();
  for (int k; (k = claim(e)) >= 0;) run_slice(fn, ctx, k, 0);
  // Every slice is claimed; wait for those others hold. On dedicated cores
  // they finish within microseconds; past the spin budget a member was
  // preempted mid-slice: yield rather than burn the CPU it may need.
  for (int spins = 0; done_.load(std::memory_order_acquire) != nth;) {
    if (++spins < kWaitSpins) {
      DFP_PAUSE();
    } else {
      sched_yield();
      spins = 0;
    }
  }
  // Every member has left the job: `ctx` (the caller's frame) is no longer
  // used, and the next job may start.
  if (failed_.load(std::memory_order_relaxed)) {
    std::exception_ptr err = std::move(error_);
    error_ = nullptr;
    failed_.store(false, std::memory_order_relaxed);
    std::rethrow_exception(err);
  }
}

void Team::worker(int member) {
  using Clock = std::chrono::steady_clock;
  // Epoch 0 is the constructor's: a job published before this thread got
  // here is still seen as new.
  std::uint32_t seen = 0;
  for (;;) {
    std::uint32_t e = epoch_.load(std::memory_order_acquire);
    if (e == seen && spin_us_ > 0) {
      // Spin for the next op of this plan, up to spin_us_ ...
      const Clock::time_point until = Clock::now() + std::chrono::microseconds(spin_us_);
      for (int i = 1; (e = epoch_.load(std::memory_order_acquire)) == seen; ++i) {
        DFP_PAUSE();
        if (i % kPausesPerClockRead == 0 && Clock::now() >= until) break;
      }
    }
    // ... then sleep in the kernel until the next job.
    while (e == seen) {
      epoch_.wait(seen, std::memory_order_acquire);
      e = epoch_.load(std::memory_order_acquire);
    }
    seen = e;
    if (stop_.load(std::memory_order_acquire)) return;
    for (int k; (k = claim(e)) >= 0;) run_slice(fn_, ctx_, k, member);
  }
}

}  // namespace dfp
