// Counts every call of glibc's allocation functions (malloc, calloc,
// realloc, aligned_alloc, posix_memalign, memalign, valloc; operator new
// calls malloc) while count_allocations::counting is set, by interposing
// them in the program. Under AddressSanitizer, whose runtime owns malloc,
// only operator new is counted. Define the functions once per program:
// include this header in exactly one source file (dfp-embed's main.cpp,
// tests/runtime/test_zero_alloc.cpp).
#pragma once

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define DFP_COUNT_ONLY_NEW 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DFP_COUNT_ONLY_NEW 1
#endif
#endif

namespace count_allocations {

inline std::atomic<bool> counting{false};
inline std::atomic<long> calls{0};
inline void note() {
  if (counting.load(std::memory_order_relaxed)) calls.fetch_add(1, std::memory_order_relaxed);
}

#ifdef DFP_COUNT_ONLY_NEW
inline constexpr const char* kCounted = "operator new (AddressSanitizer build)";
#else
inline constexpr const char* kCounted =
    "malloc, calloc, realloc, aligned_alloc, posix_memalign, memalign, valloc, operator new";
#endif

}  // namespace count_allocations

#ifdef DFP_COUNT_ONLY_NEW
// Not inlined: GCC would otherwise see free() meet a pointer from operator
// new at the call site (-Wmismatched-new-delete), though both sides are these.
[[gnu::noinline]] void* operator new(std::size_t n) {
  count_allocations::note();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void* operator new[](std::size_t n) { return operator new(n); }
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* __libc_valloc(std::size_t);

void* malloc(std::size_t n) {
  count_allocations::note();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  count_allocations::note();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  count_allocations::note();
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t al, std::size_t n) {
  count_allocations::note();
  return __libc_memalign(al, n);
}
void* memalign(std::size_t al, std::size_t n) {
  count_allocations::note();
  return __libc_memalign(al, n);
}
void* valloc(std::size_t n) {
  count_allocations::note();
  return __libc_valloc(n);
}
int posix_memalign(void** p, std::size_t al, std::size_t n) {
  count_allocations::note();
  *p = __libc_memalign(al, n);
  return *p ? 0 : ENOMEM;
}
}
#endif
