// An allocation a reader cannot make, within its budget, is a dfp::Error
// naming what needed it and how much — not std::bad_alloc. The case runs in a
// forked child (this executable starts no threads) whose address space is
// limited (RLIMIT_AS); AddressSanitizer reserves terabytes of shadow memory
// up front and cannot run under such a limit, so under ASan it is skipped.
#include <doctest/doctest.h>

#include <sys/resource.h>
#include <unistd.h>

#include <cstring>
#include <functional>
#include <string>

#include "model/io/readers.h"
#include "tests/io/io_test_util.h"
#include "tests/common/skip.h"
#include "tests/reliability/child.h"

#ifndef DFP_TEST_ASAN
namespace {

// f() in a child limited to `headroom` bytes of address space beyond what it
// maps at the fork: its dfp::Error message, "no error", or "bad_alloc".
std::string in_child(std::size_t headroom, const std::function<void()>& f) {
  return dfp::test::in_child([&] {
    std::string msg = "no error";
    long pages = 0;
    if (FILE* s = std::fopen("/proc/self/statm", "r")) {
      if (std::fscanf(s, "%ld", &pages) != 1) pages = 0;
      std::fclose(s);
    }
    const rlim_t limit = rlim_t(pages) * rlim_t(sysconf(_SC_PAGESIZE)) + headroom;
    struct rlimit rl = {limit, limit};
    if (setrlimit(RLIMIT_AS, &rl) != 0) {
      msg = std::string("child: setrlimit: ") + std::strerror(errno);
    } else {
      try {
        f();
      } catch (const dfp::Error& e) {
        msg = e.what();
      } catch (const std::bad_alloc&) {
        msg = "bad_alloc";
      }
    }
    return msg;
  });
}

}  // namespace

TEST_CASE("a tensor the reader cannot allocate within its budget is a named error") {
  using namespace dfp::io;
  // A stride-0 view materialising 1 GiB, within a 2 GiB budget, in a child
  // that has 256 MiB to spare.
  test::Pickle p;
  p.proto().empty_dict().mark();
  p.str("w").tensor("0", 1, 0, {1 << 28}, {0});
  p.setitems().stop();
  const auto zip = test::pth_zip(p, {{"0", std::vector<std::uint8_t>(4, 0)}});
  ReadLimits limits;
  limits.max_bytes = std::uint64_t(2) << 30;
  const std::string e = in_child(std::size_t(256) << 20, [&] { read_pth(zip.data(), zip.size(), "oom.pth", limits); });
  CHECK(e == "oom.pth: tensor 'w': cannot allocate 1073741824 bytes (out of memory)");
}
#else
TEST_CASE("out of memory under ASan") { dfp::test::skip("ASan cannot run under RLIMIT_AS"); }
#endif
