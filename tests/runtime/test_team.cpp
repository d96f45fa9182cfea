// Team::split: every index once, in aligned slices, on members 0 .. size()-1;
// more slices than members when asked; small work stays on the caller.
#include <doctest/doctest.h>

#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "runtime/team.h"

using namespace dfp;

namespace {

struct Slice {
  int begin, end, member;
  std::thread::id thread;
};

std::vector<Slice> run_split(Team& team, int n, int align, long work, int per_member) {
  std::mutex mu;
  std::vector<Slice> seen;
  team.split(
      n, align, work,
      [&](int b, int e, int member) {
        std::lock_guard<std::mutex> lock(mu);
        seen.push_back({b, e, member, std::this_thread::get_id()});
      },
      per_member);
  return seen;
}

void check_cover(const std::vector<Slice>& slices, int n, int align, int members) {
  std::vector<int> hits(static_cast<std::size_t>(n), 0);
  for (const Slice& s : slices) {
    CHECK(s.begin < s.end);
    CHECK(s.begin % align == 0);
    CHECK((s.end % align == 0 || s.end == n));
    CHECK(s.member >= 0);
    CHECK(s.member < members);
    for (int i = s.begin; i < s.end; ++i) ++hits[std::size_t(i)];
  }
  for (int i = 0; i < n; ++i) CHECK(hits[std::size_t(i)] == 1);
}

}  // namespace

TEST_CASE("Team::split covers [0, n) once in aligned slices, one per member by default") {
  Team team(2, {});
  for (int n : {2, 17, 192, 4480}) {
    for (int align : {1, 12, 16}) {
      CAPTURE(n);
      CAPTURE(align);
      const auto s = run_split(team, n, align, 1L << 30, 1);
      check_cover(s, n, align, 2);
      const int chunks = (n + align - 1) / align;
      CHECK(int(s.size()) == (chunks >= 2 ? 2 : 1));
    }
  }
}

TEST_CASE("Team::split with per_member > 1 makes that many slices per member, members stay in range") {
  Team team(2, {});
  const auto s = run_split(team, 4480, 12, 1L << 30, 4);
  check_cover(s, 4480, 12, 2);
  CHECK(s.size() == 8);
  // Fewer aligned chunks than slices asked for: one slice per chunk.
  const auto few = run_split(team, 50, 12, 1L << 30, 4);
  check_cover(few, 50, 12, 2);
  CHECK(few.size() == 5);
  // The member index is a thread's own: one id per member seen.
  for (const Slice& a : s)
    for (const Slice& b : s)
      if (a.member == b.member) CHECK(a.thread == b.thread);
}

TEST_CASE("Team::split runs small work and one-member teams on the caller alone") {
  Team team(2, {}), solo(1, {});
  const auto small = run_split(team, 192, 16, Team::kMinParallelWork - 1, 4);
  REQUIRE(small.size() == 1);
  CHECK(small[0].begin == 0);
  CHECK(small[0].end == 192);
  CHECK(small[0].thread == std::this_thread::get_id());
  const auto one = run_split(solo, 192, 16, 1L << 30, 4);
  REQUIRE(one.size() == 1);
  CHECK(one[0].member == 0);
  CHECK(one[0].thread == std::this_thread::get_id());
}

TEST_CASE("an unpinned team's worker may use every CPU of the process, even when its creator is pinned") {
  // An earlier planner pins the thread that builds it; an unpinned team built
  // on that thread must not inherit the one CPU.
  const std::vector<int> cpus = allowed_cpus();
  REQUIRE(!cpus.empty());
  cpu_set_t saved;
  REQUIRE(pthread_getaffinity_np(pthread_self(), sizeof(saved), &saved) == 0);
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpus[0], &one);
  REQUIRE(pthread_setaffinity_np(pthread_self(), sizeof(one), &one) == 0);
  int worker_cpus = -1;
  {
    Team team(2, {});
    std::mutex mu;
    // Slow slices, so the worker surely claims one.
    team.split(
        64, 1, 1L << 30,
        [&](int, int, int member) {
          if (member == 1) {
            cpu_set_t mine;
            CPU_ZERO(&mine);
            pthread_getaffinity_np(pthread_self(), sizeof(mine), &mine);
            std::lock_guard<std::mutex> lock(mu);
            worker_cpus = CPU_COUNT(&mine);
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
        },
        8);
  }
  REQUIRE(pthread_setaffinity_np(pthread_self(), sizeof(saved), &saved) == 0);
  CHECK(worker_cpus == int(cpus.size()));
}
