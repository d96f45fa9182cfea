// dfp::lock_memory(): the errors name RLIMIT_MEMLOCK. Each case runs in a
// forked child (this executable starts no threads, so the child may
// allocate), which lowers its own limit and drops its privileges first.
// AddressSanitizer intercepts mlockall as a no-op that succeeds (locking its
// shadow memory would be ruinous), so under ASan there is nothing to test.
#include <doctest/doctest.h>

#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <optional>
#include <string>

#include <dfp/error.h>
#include <dfp/realtime.h>
#include "tests/common/skip.h"
#include "tests/reliability/child.h"

namespace {

// Runs lock_memory() in a child whose RLIMIT_MEMLOCK is `limit` bytes (if
// given) and, if it was root and `drop_privileges`, that runs as nobody (no
// CAP_IPC_LOCK). Returns the error message, "locked" on success, or
// "child: ..." when the child could not set itself up.
std::string lock_in_child(std::optional<rlim_t> limit, bool drop_privileges) {
#ifdef DFP_TEST_ASAN
  dfp::test::skip("ASan makes mlockall a no-op");
#endif
  return dfp::test::in_child([&] {
    std::string msg;
    struct rlimit rl = {limit.value_or(0), limit.value_or(0)};
    if (limit && setrlimit(RLIMIT_MEMLOCK, &rl) != 0) {
      msg = std::string("child: setrlimit: ") + std::strerror(errno);
    } else if (drop_privileges && geteuid() == 0 && (setgid(65534) != 0 || setuid(65534) != 0)) {
      msg = std::string("child: setuid: ") + std::strerror(errno);
    } else {
      try {
        dfp::lock_memory();
        msg = "locked";
        dfp::unlock_memory();
      } catch (const dfp::Error& e) {
        msg = e.what();
      }
    }
    return msg;
  });
}

}  // namespace

TEST_CASE("lock_memory without permission: EPERM naming RLIMIT_MEMLOCK") {
  const std::string e = lock_in_child(0, true);
  if (e.rfind("child: ", 0) == 0) dfp::test::skip(e);  // this case's CTest entry (tests/reliability/CMakeLists.txt)
  CAPTURE(e);
  CHECK(e.rfind("lock_memory: mlockall(MCL_CURRENT | MCL_FUTURE) failed: EPERM (", 0) == 0);
  CHECK(e.find("RLIMIT_MEMLOCK is 0 bytes (hard limit 0 bytes) and the process lacks CAP_IPC_LOCK") != std::string::npos);
  CHECK(e.find("ulimit -l") != std::string::npos);
}

TEST_CASE("lock_memory over the limit: ENOMEM naming RLIMIT_MEMLOCK") {
  const std::string e = lock_in_child(4096, true);
  if (e.rfind("child: ", 0) == 0) dfp::test::skip(e);  // this case's CTest entry (tests/reliability/CMakeLists.txt)
  CAPTURE(e);
  CHECK(e.rfind("lock_memory: mlockall(MCL_CURRENT | MCL_FUTURE) failed: ENOMEM (", 0) == 0);
  CHECK(e.find("the process maps more memory than RLIMIT_MEMLOCK is 4096 bytes (hard limit 4096 bytes) allows") !=
        std::string::npos);
}

TEST_CASE("lock_memory locks where the limit or CAP_IPC_LOCK allows it") {
  const std::string e = lock_in_child(std::nullopt, false);
  // Locked, or this machine's limit is too low for the test process and the error says so.
  CAPTURE(e);
  CHECK((e == "locked" || e.find("RLIMIT_MEMLOCK") != std::string::npos));
}
