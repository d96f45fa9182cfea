#include "runtime/team.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>

#include "model/io/error.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define DFP_PAUSE() _mm_pause()
#else
#define DFP_PAUSE() std::atomic_signal_fence(std::memory_order_seq_cst)
#endif

namespace dfp {

namespace {

// How long a worker spins for the next op before it sleeps on the epoch
// (a futex): long enough to span the gaps between the ops of one plan,
// short enough that an idle planner costs nothing between 10 Hz cycles.
constexpr int kSpinIterations = 1 << 17;
// How long the caller spins for the others to finish an op before it yields.
constexpr int kWaitSpins = 1 << 12;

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
// earlier planner pinned to one CPU (then both members would share it).
// Best effort: pinning was not asked for, so a CPU set the kernel refuses
// (CPUs taken away since start-up) leaves the inherited affinity.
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

// Captured when the library is loaded, before any planner pinned a thread:
// a planner pins its constructing thread, and a later planner asking that
// thread's affinity would see one CPU and put its workers beside it.
const std::vector<int> kStartupCpus = cpus_of_calling_thread();

}  // namespace

std::vector<int> allowed_cpus() { return kStartupCpus.empty() ? cpus_of_calling_thread() : kStartupCpus; }

Team::Team(int threads, const std::vector<int>& cores) : n_(std::max(1, threads)), cores_(cores) {
  if (!cores_.empty() && int(cores_.size()) != n_)
    throw Error("planner: " + std::to_string(cores_.size()) + " cores given for " + std::to_string(n_) + " threads");
  if (!cores_.empty()) pin(pthread_self(), cores_[0]);
  threads_.reserve(std::size_t(n_ - 1));
  try {
    for (int i = 1; i < n_; ++i) {
      threads_.emplace_back([this, i] { worker(i); });
      if (!cores_.empty()) {
        pin(threads_.back().native_handle(), cores_[std::size_t(i)]);
      } else {
        unpin(threads_.back().native_handle(), allowed_cpus());
      }
    }
  } catch (...) {
    stop_workers();  // a joinable std::thread left behind would terminate the process
    throw;
  }
}

Team::~Team() { stop_workers(); }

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

void Team::run(int nth, void* ctx, Fn fn) {
  ctx_ = ctx;
  fn_ = fn;
  const std::uint32_t e = ++serial_;
  done_.store(0, std::memory_order_relaxed);
  state_.store(std::uint64_t(e) << 32 | std::uint64_t(nth) << 16, std::memory_order_release);
  epoch_.store(e, std::memory_order_release);
  // Wakes workers that fell asleep; no system call when none waits.
  epoch_.notify_all();
  for (int k; (k = claim(e)) >= 0;) {
    fn(ctx, k, 0);
    done_.fetch_add(1, std::memory_order_acq_rel);
  }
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
}

void Team::worker(int member) {
  // Epoch 0 is the constructor's: a job published before this thread got
  // here is still seen as new.
  std::uint32_t seen = 0;
  for (;;) {
    std::uint32_t e;
    int spins = 0;
    while ((e = epoch_.load(std::memory_order_acquire)) == seen) {
      if (++spins < kSpinIterations) {
        DFP_PAUSE();
      } else {
        epoch_.wait(seen, std::memory_order_acquire);
        spins = 0;
      }
    }
    seen = e;
    if (stop_.load(std::memory_order_acquire)) return;
    for (int k; (k = claim(e)) >= 0;) {
      fn_(ctx_, k, member);
      done_.fetch_add(1, std::memory_order_acq_rel);
    }
  }
}

}  // namespace dfp
