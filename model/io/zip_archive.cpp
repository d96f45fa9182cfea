#include "model/io/zip_archive.h"

#include <zip.h>

#include <algorithm>
#include <cstdio>
#include <memory>

#include "model/io/detail.h"
#include <dfp/error.h>

namespace dfp::io {

namespace {

std::uint32_t le32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}
std::uint16_t le16(const std::uint8_t* p) { return std::uint16_t(p[0] | p[1] << 8); }

// libzip refuses an archive that names a member twice ("File already
// exists") without saying which: find the first repeated name in the central
// directory (the end record, then its entries, every read bounds-checked).
// Empty when the directory cannot be walked (a zip64 archive, say).
std::string repeated_member(const std::uint8_t* data, std::size_t size) {
  if (size < 22) return {};
  std::size_t eocd = size - 22;
  const std::size_t lowest = size > 22 + 65535 ? size - 22 - 65535 : 0;
  while (le32(data + eocd) != 0x06054b50) {
    if (eocd == lowest) return {};
    --eocd;
  }
  const std::size_t entries = le16(data + eocd + 10);
  std::size_t p = le32(data + eocd + 16);
  std::vector<std::string> seen;
  for (std::size_t i = 0; i < entries; ++i) {
    if (p > eocd || eocd - p < 46 || le32(data + p) != 0x02014b50) return {};
    const std::size_t n = le16(data + p + 28), extra = le16(data + p + 30), comment = le16(data + p + 32);
    if (eocd - p - 46 < n) return {};
    std::string name(reinterpret_cast<const char*>(data + p + 46), n);
    if (std::find(seen.begin(), seen.end(), name) != seen.end()) return name;
    seen.push_back(std::move(name));
    p += 46 + n + extra + comment;
  }
  return {};
}

struct ZipErrorGuard {
  zip_error_t e;
  ZipErrorGuard() { zip_error_init(&e); }
  ~ZipErrorGuard() { zip_error_fini(&e); }
  const char* str() { return zip_error_strerror(&e); }
};

}  // namespace

ZipReader::ZipReader(const std::uint8_t* data, std::size_t size, std::string name)
    : name_(std::move(name)), archive_size_(size) {
  ZipErrorGuard err;
  // libzip opens an empty buffer as an empty archive; an empty file is no archive.
  if (size == 0) throw Error(name_ + ": cannot read zip archive: empty file");
  zip_source_t* src = zip_source_buffer_create(data, size, 0, &err.e);
  if (!src) throw Error(name_ + ": cannot read zip archive: " + err.str());
  za_ = zip_open_from_source(src, ZIP_RDONLY | ZIP_CHECKCONS, &err.e);
  if (!za_) {
    zip_source_free(src);
    if (zip_error_code_zip(&err.e) == ZIP_ER_EXISTS)
      if (const std::string dup = repeated_member(data, size); !dup.empty())
        throw Error(name_ + ": zip archive names the member " + detail::quote(dup) + " twice");
    throw Error(name_ + ": cannot read zip archive: " + err.str());
  }
  const zip_int64_t n = zip_get_num_entries(za_, 0);
  names_.reserve(static_cast<std::size_t>(n > 0 ? n : 0));
  for (zip_int64_t i = 0; i < n; ++i) {
    const char* nm = zip_get_name(za_, static_cast<zip_uint64_t>(i), ZIP_FL_ENC_RAW);
    if (!nm) {
      std::string msg = name_ + ": zip entry " + std::to_string(i) + ": " + zip_strerror(za_);
      zip_discard(za_);
      za_ = nullptr;
      throw Error(msg);
    }
    names_.emplace_back(nm);
  }
}

ZipReader::~ZipReader() {
  if (za_) zip_discard(za_);
}

long ZipReader::find(const std::string& entry) const {
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == entry) return static_cast<long>(i);
  return -1;
}

std::uint64_t ZipReader::entry_size(std::size_t i) const {
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_stat_index(za_, i, 0, &st) != 0 || !(st.valid & ZIP_STAT_SIZE))
    throw Error(name_ + ": zip entry '" + names_[i] + "': cannot stat: " + zip_strerror(za_));
  return st.size;
}

std::vector<std::uint8_t> ZipReader::read(std::size_t i, detail::Budget* budget) const {
  const std::uint64_t size = entry_size(i);
  {
    // Refuse sizes no archive of this length can hold before allocating:
    // stored data cannot exceed the archive, deflate expands at most ~1032:1.
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(za_, i, 0, &st) == 0 && (st.valid & ZIP_STAT_COMP_SIZE)) {
      const bool stored = (st.valid & ZIP_STAT_COMP_METHOD) && st.comp_method == ZIP_CM_STORE;
      const std::uint64_t limit = st.comp_size > archive_size_ ? 0 : stored ? st.comp_size : st.comp_size * 1100 + 4096;
      if (size > limit)
        throw Error(name_ + ": zip entry '" + names_[i] + "': claims " + std::to_string(size) + " bytes from " +
                    std::to_string(st.comp_size) + " compressed bytes in an archive of " +
                    std::to_string(archive_size_));
    }
  }
  if (budget) budget->take(size, name_ + ": zip entry '" + names_[i] + "'");
  zip_file_t* f = zip_fopen_index(za_, i, 0);
  if (!f) throw Error(name_ + ": zip entry '" + names_[i] + "': cannot open: " + zip_strerror(za_));
  std::unique_ptr<zip_file_t, int (*)(zip_file_t*)> guard(f, zip_fclose);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(size));
  std::uint64_t got = 0;
  while (got < size) {
    const zip_int64_t n = zip_fread(f, out.data() + got, size - got);
    if (n < 0)
      throw Error(name_ + ": zip entry '" + names_[i] + "': read failed: " + zip_file_strerror(f));
    if (n == 0) break;
    got += static_cast<std::uint64_t>(n);
  }
  if (got != size)
    throw Error(name_ + ": zip entry '" + names_[i] + "': expected " + std::to_string(size) +
                " bytes, read " + std::to_string(got));
  // Read once more to reach EOF so libzip verifies the CRC of the entry.
  std::uint8_t extra;
  const zip_int64_t n = zip_fread(f, &extra, 1);
  if (n < 0)
    throw Error(name_ + ": zip entry '" + names_[i] + "': read failed: " + zip_file_strerror(f));
  if (n > 0)
    throw Error(name_ + ": zip entry '" + names_[i] + "': longer than its recorded size " +
                std::to_string(size));
  return out;
}

std::vector<std::uint8_t> build_zip(const std::vector<ZipMember>& members, bool deflate) {
  ZipErrorGuard err;
  zip_source_t* src = zip_source_buffer_create(nullptr, 0, 0, &err.e);
  if (!src) throw Error(std::string("cannot create zip buffer: ") + err.str());
  zip_source_keep(src);
  std::unique_ptr<zip_source_t, void (*)(zip_source_t*)> src_guard(src, zip_source_free);
  zip_t* za = zip_open_from_source(src, ZIP_TRUNCATE, &err.e);
  if (!za) {
    zip_source_free(src);  // the reference zip_open_from_source did not take
    throw Error(std::string("cannot create zip archive: ") + err.str());
  }
  auto fail = [&](const std::string& what) {
    std::string msg = what + ": " + zip_strerror(za);
    zip_discard(za);
    throw Error(msg);
  };
  for (const ZipMember& m : members) {
    static const std::uint8_t empty = 0;
    zip_source_t* s = zip_source_buffer(za, m.data.empty() ? &empty : m.data.data(), m.data.size(), 0);
    if (!s) fail("zip member '" + m.name + "'");
    const zip_int64_t idx = zip_file_add(za, m.name.c_str(), s, ZIP_FL_ENC_UTF_8 | ZIP_FL_OVERWRITE);
    if (idx < 0) {
      zip_source_free(s);
      fail("zip member '" + m.name + "'");
    }
    const auto u = static_cast<zip_uint64_t>(idx);
    if (zip_set_file_compression(za, u, deflate ? ZIP_CM_DEFLATE : ZIP_CM_STORE, 0) != 0) fail("zip member '" + m.name + "'");
    // 1980-01-01 00:00 local time: reproducible archives.
    if (zip_file_set_mtime(za, u, 315532800 + 43200, 0) != 0) fail("zip member '" + m.name + "'");
  }
  if (zip_close(za) != 0) fail("cannot write zip archive");

  if (zip_source_open(src) != 0) throw Error("cannot reopen zip buffer");
  std::vector<std::uint8_t> out;
  if (zip_source_seek(src, 0, SEEK_END) == 0) {
    const zip_int64_t size = zip_source_tell(src);
    if (size < 0 || zip_source_seek(src, 0, SEEK_SET) != 0) {
      zip_source_close(src);
      throw Error("cannot size zip buffer");
    }
    out.resize(static_cast<std::size_t>(size));
    zip_uint64_t got = 0;
    while (got < out.size()) {
      const zip_int64_t n = zip_source_read(src, out.data() + got, out.size() - got);
      if (n <= 0) break;
      got += static_cast<zip_uint64_t>(n);
    }
    zip_source_close(src);
    if (got != out.size()) throw Error("cannot read back zip buffer");
  } else {
    zip_source_close(src);
    throw Error("cannot seek zip buffer");
  }
  return out;
}

}  // namespace dfp::io
