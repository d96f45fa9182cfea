#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <new>
#include <sys/stat.h>
#include <unistd.h>

#include "model/io/readers.h"

namespace dfp::io {

std::vector<std::uint8_t> read_file(const std::string& path, std::uint64_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error(path + ": cannot open: " + std::strerror(errno));
  std::vector<std::uint8_t> data;
  struct stat st {};
  auto too_big = [&](std::uint64_t n) {
    ::close(fd);
    throw Error(path + ": " + std::to_string(n) + " bytes, more than the read budget of " + std::to_string(max_bytes) +
                " bytes");
  };
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    if (std::uint64_t(st.st_size) > max_bytes) too_big(std::uint64_t(st.st_size));
    try {
      data.reserve(static_cast<std::size_t>(st.st_size));
    } catch (const std::bad_alloc&) {
      ::close(fd);
      throw Error(path + ": cannot allocate " + std::to_string(st.st_size) + " bytes to read it (out of memory)");
    }
  }
  std::uint8_t buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      throw Error(path + ": cannot read: " + std::strerror(e));
    }
    if (n == 0) break;
    if (data.size() + std::size_t(n) > max_bytes) too_big(data.size() + std::size_t(n));
    data.insert(data.end(), buf, buf + n);
  }
  ::close(fd);
  return data;
}

}  // namespace dfp::io
