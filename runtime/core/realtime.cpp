#include <dfp/realtime.h>

#include <sys/mman.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstring>
#include <string>

#include <dfp/error.h>

namespace dfp {

namespace {

std::string limit_str(rlim_t v) { return v == RLIM_INFINITY ? std::string("unlimited") : std::to_string(v) + " bytes"; }

}  // namespace

void lock_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return;
  const int e = errno;
  struct rlimit rl {};
  const bool have = getrlimit(RLIMIT_MEMLOCK, &rl) == 0;
  const std::string limit =
      have ? "RLIMIT_MEMLOCK is " + limit_str(rl.rlim_cur) + " (hard limit " + limit_str(rl.rlim_max) + ")"
           : std::string("RLIMIT_MEMLOCK is unknown (getrlimit failed)");
  const std::string fix =
      "; raise it (ulimit -l unlimited, memlock in /etc/security/limits.conf, LimitMEMLOCK= in a systemd unit) "
      "or grant the process CAP_IPC_LOCK";
  const std::string what = "lock_memory: mlockall(MCL_CURRENT | MCL_FUTURE) failed: ";
  if (e == EPERM)
    throw Error(what + "EPERM (" + std::strerror(e) + "): " + limit + " and the process lacks CAP_IPC_LOCK" + fix);
  if (e == ENOMEM)
    throw Error(what + "ENOMEM (" + std::strerror(e) + "): the process maps more memory than " + limit + " allows" +
                fix);
  throw Error(what + std::strerror(e) + " (errno " + std::to_string(e) + "); " + limit);
}

void unlock_memory() noexcept { munlockall(); }

}  // namespace dfp
