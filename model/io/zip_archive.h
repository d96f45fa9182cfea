// Thin RAII wrapper over libzip for reading an archive held in memory, and
// for building an (uncompressed) archive in memory. Internal to model/io/;
// the tests use build_zip() to assemble malformed inputs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

struct zip;

namespace dfp::io {

namespace detail {
class Budget;
}

class ZipReader {
 public:
  // `data` must outlive the reader. `name` prefixes every error message.
  ZipReader(const std::uint8_t* data, std::size_t size, std::string name);
  ~ZipReader();
  ZipReader(const ZipReader&) = delete;
  ZipReader& operator=(const ZipReader&) = delete;

  std::size_t size() const { return names_.size(); }
  const std::string& entry_name(std::size_t i) const { return names_[i]; }
  const std::vector<std::string>& entry_names() const { return names_; }
  // Index of an entry, or -1.
  long find(const std::string& entry) const;
  // Uncompressed size as recorded in the central directory.
  std::uint64_t entry_size(std::size_t i) const;
  // The whole uncompressed entry (CRC checked by libzip), its recorded size
  // taken from `budget` (when given) before anything is decompressed.
  std::vector<std::uint8_t> read(std::size_t i, detail::Budget* budget = nullptr) const;

 private:
  std::string name_;
  std::uint64_t archive_size_ = 0;
  struct zip* za_ = nullptr;
  std::vector<std::string> names_;
};

struct ZipMember {
  std::string name;
  std::vector<std::uint8_t> data;
};

// An archive of the members, stored (or deflated), with fixed timestamps.
std::vector<std::uint8_t> build_zip(const std::vector<ZipMember>& members, bool deflate = false);

}  // namespace dfp::io
