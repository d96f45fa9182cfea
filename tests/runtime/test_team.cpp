// Team::split: every index once, in aligned slices, on members 0 .. size()-1;
// more slices than members when asked; small work stays on the caller.
#include <doctest/doctest.h>

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "runtime/core/team.h"
#include "tests/common/cases.h"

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

TEST_CASE("each member counts the slices it ran; the worker of a 2-member team takes part") {
  Team team(2, {});
  const std::uint64_t before0 = team.slices_run(0), before1 = team.slices_run(1);
  // Slow slices: whichever member is free claims the next one, so the worker
  // surely gets some while the caller sleeps in its own.
  std::atomic<int> ran{0};
  team.split(
      16, 1, 1L << 30,
      [&](int, int, int) {
        ran.fetch_add(1);
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      },
      8);
  CHECK(ran.load() == 16);
  const std::uint64_t got0 = team.slices_run(0) - before0, got1 = team.slices_run(1) - before1;
  CHECK(got0 + got1 == 16);
  CHECK(got1 > 0);
  CHECK(team.slices_run(2) == 0);  // no such member
  // Work too small to share runs on the caller: counted as member 0's.
  (void)run_split(team, 8, 1, 1, 1);
  CHECK(team.slices_run(0) - before0 == got0 + 1);
}

namespace {

// A split of two slices, one per member (the caller holds its slice until
// the worker has started the other), where member `thrower` throws and the
// other member's slice takes 30 ms: what the caller saw.
struct Outcome {
  std::string error;
  bool others_finished;  // the other slice had ended when the exception arrived
};

Outcome throwing_split(Team& team, int thrower) {
  std::atomic<bool> worker_started{false};
  std::atomic<int> finished{0};
  Outcome o{"no exception", false};
  try {
    team.split(
        2, 1, 1L << 30,
        [&](int, int, int member) {
          if (member == 0) {
            for (int i = 0; i < 10000 && !worker_started.load(); ++i)
              std::this_thread::sleep_for(std::chrono::milliseconds(1));
          } else {
            worker_started.store(true);
          }
          if (member == thrower) throw Error("slice on member " + std::to_string(member) + " failed");
          std::this_thread::sleep_for(std::chrono::milliseconds(30));
          finished.fetch_add(1);  // the caller's frame: must not be touched after split() returned
        },
        1);
  } catch (const Error& e) {
    o.error = e.what();
    o.others_finished = finished.load() == 1;
  }
  return o;
}

}  // namespace

TEST_CASE("an exception on any member reaches the caller after every member left the job") {
  Team team(2, {});
  for (int thrower : {0, 1}) {
    CAPTURE(thrower);
    const Outcome o = throwing_split(team, thrower);
    CHECK(o.error == "slice on member " + std::to_string(thrower) + " failed");
    CHECK(o.others_finished);
    // The team is usable afterwards.
    check_cover(run_split(team, 192, 16, 1L << 30, 2), 192, 16, 2);
  }
}

TEST_CASE("a worker sleeps in the kernel after spinning spin_us") {
  // The process's CPU time while the only other thread (the worker) idles
  // and the caller sleeps: a spinning worker would use all of the 300 ms.
  auto cpu_ms = [](clockid_t id) {
    timespec ts{};
    clock_gettime(id, &ts);
    return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
  };
  Team team(2, {}, 1000);  // 1 ms of spinning after each job
  check_cover(run_split(team, 64, 1, 1L << 30, 2), 64, 1, 2);
  const double p0 = cpu_ms(CLOCK_PROCESS_CPUTIME_ID), t0 = cpu_ms(CLOCK_THREAD_CPUTIME_ID);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const double others = (cpu_ms(CLOCK_PROCESS_CPUTIME_ID) - p0) - (cpu_ms(CLOCK_THREAD_CPUTIME_ID) - t0);
  CHECK(others < 100.0);
  // spin_us = 0: straight to sleep; jobs still run on both members.
  Team sleeper(2, {}, 0);
  for (int i = 0; i < 3; ++i) check_cover(run_split(sleeper, 64, 1, 1L << 30, 2), 64, 1, 2);
}

namespace {

cpu_set_t affinity_of_this_thread() {
  cpu_set_t s;
  CPU_ZERO(&s);
  REQUIRE(pthread_getaffinity_np(pthread_self(), sizeof(s), &s) == 0);
  return s;
}

bool has_affinity(const cpu_set_t& want) {
  const cpu_set_t now = affinity_of_this_thread();
  return CPU_EQUAL(&now, &want);
}

}  // namespace

TEST_CASE("the caller's CPU affinity: untouched by default, pinned with pin_caller and restored afterwards") {
  const std::vector<int> cpus = allowed_cpus();
  REQUIRE(cpus.size() >= 2);  // otherwise pinning the caller would change nothing visible
  // The caller may use every CPU of the process.
  const cpu_set_t all = affinity_of_this_thread();
  REQUIRE(CPU_COUNT(&all) == int(cpus.size()));
  auto model = test::load_case("dfp_small");
  const Scene scene = Scene::from_npz(test::data("dfp_small/scene_0.npz"), model->config());
  {
    Planner p(model);  // 2 threads, pinned (the default)
    CHECK(p.cores() == std::vector<int>{-1, cpus[1]});
    CHECK(has_affinity(all));
    (void)p.plan(scene);
    CHECK(has_affinity(all));
  }
  CHECK(has_affinity(all));
  {
    PlannerOptions o;
    o.pin_caller = true;
    Planner p(model, o);
    CHECK(p.cores() == std::vector<int>{cpus[0], cpus[1]});
    const cpu_set_t pinned = affinity_of_this_thread();
    CHECK(CPU_COUNT(&pinned) == 1);
    CHECK(CPU_ISSET(cpus[0], &pinned));
    (void)p.plan(scene);
  }
  CHECK(has_affinity(all));
  // A thread the application pinned itself keeps its own choice.
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpus[1], &one);
  REQUIRE(pthread_setaffinity_np(pthread_self(), sizeof(one), &one) == 0);
  {
    Planner p(model);
    (void)p.plan(scene);
  }
  CHECK(has_affinity(one));
  {
    PlannerOptions o;
    o.pin_caller = true;
    Planner p(model, o);
  }
  CHECK(has_affinity(one));
  REQUIRE(pthread_setaffinity_np(pthread_self(), sizeof(all), &all) == 0);
  // Bad CPU lists are errors naming the numbers, and change nothing.
  PlannerOptions bad;
  bad.cores = {0};
  CHECK_THROWS_WITH_AS(Planner(model, bad), "Planner: 1 cores given for threads = 2, expected one per thread (or none)",
                       Error);
  bad.cores = {0, -7};
  CHECK_THROWS_WITH_AS(Planner(model, bad), "Planner: cores[1] = -7, expected a CPU number 0 .. 1023",
                       Error);
  CHECK(has_affinity(all));
}

TEST_CASE("a planner on 2 threads runs slices on its second thread") {
  auto model = test::load_case("dfp_small");
  const Scene worst = Scene::worst_case(model->config());
  Planner two(model);
  REQUIRE(two.threads() == 2);
  // A plan hands hundreds of jobs to the team; on a loaded machine the worker
  // may sleep through one plan, not through twenty.
  for (int i = 0; i < 20 && two.slices_run(1) == 0; ++i) (void)two.plan(worst);
  CHECK(two.slices_run(1) > 0);
  CHECK(two.slices_run(0) > 0);
  CHECK(two.slices_run(2) == 0);
  PlannerOptions o;
  o.threads = 1;
  Planner one(model, o);
  (void)one.plan(worst);
  CHECK(one.slices_run(0) > 0);
  CHECK(one.slices_run(1) == 0);
}
