// The forked-child harness of the reliability tests that change a process
// limit (test_out_of_memory: RLIMIT_AS; test_realtime: RLIMIT_MEMLOCK and
// the user): the case runs in a child, so the limit never reaches the test
// runner. The test executables start no threads, so the child may allocate.
#pragma once

#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <functional>
#include <string>

// DFP_TEST_ASAN: AddressSanitizer is on (its shadow memory defeats both
// limits, so those cases compile out).
#if defined(__SANITIZE_ADDRESS__)
#define DFP_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DFP_TEST_ASAN 1
#endif
#endif

namespace dfp::test {

// Runs `body` in a forked child and returns the string it returned, read
// through a pipe; checks that the child exited normally.
inline std::string in_child(const std::function<std::string()>& body) {
  int fds[2];
  REQUIRE(pipe(fds) == 0);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    close(fds[0]);
    const std::string msg = body();
    if (write(fds[1], msg.data(), msg.size()) < 0) _exit(2);
    _exit(0);
  }
  close(fds[1]);
  std::string msg;
  char buf[512];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) msg.append(buf, std::size_t(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  CHECK(WIFEXITED(status));
  return msg;
}

}  // namespace dfp::test
