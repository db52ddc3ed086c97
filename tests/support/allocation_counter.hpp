// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Counts heap allocations (malloc family and operator new) inside a scope.
///
/// Include in exactly one translation unit of a test executable. Without AddressSanitizer the
/// malloc family is interposed (glibc's __libc_* entry points), so allocations made by Eigen,
/// the standard library or anything else are seen; under ASan (which owns malloc) only operator
/// new is counted, and Eigen's own EIGEN_RUNTIME_NO_MALLOC check covers Eigen.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define PRESCIENT_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PRESCIENT_TEST_ASAN 1
#endif
#endif

namespace prescient::test {
inline std::atomic<bool> counting{false};
inline std::atomic<long> allocations{0};

/// RAII scope: allocations inside it are counted.
class AllocationScope {
 public:
  AllocationScope() noexcept {
    allocations = 0;
    counting = true;
  }
  ~AllocationScope() { counting = false; }
  [[nodiscard]] long count() const noexcept { return allocations.load(); }
};

inline void note_allocation() noexcept {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace prescient::test

#ifndef PRESCIENT_TEST_ASAN
extern "C" {
void* __libc_malloc(std::size_t) noexcept;
void* __libc_calloc(std::size_t, std::size_t) noexcept;
void* __libc_realloc(void*, std::size_t) noexcept;
void* __libc_memalign(std::size_t, std::size_t) noexcept;
void* malloc(std::size_t n) noexcept {
  prescient::test::note_allocation();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) noexcept {
  prescient::test::note_allocation();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) noexcept {
  prescient::test::note_allocation();
  return __libc_realloc(p, n);
}
int posix_memalign(void** out, std::size_t align, std::size_t n) noexcept {
  prescient::test::note_allocation();
  *out = __libc_memalign(align, n);
  return *out ? 0 : 12;
}
void* aligned_alloc(std::size_t align, std::size_t n) noexcept {
  prescient::test::note_allocation();
  return __libc_memalign(align, n);
}
}
#endif

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"  // new/delete here are malloc/free on purpose
#endif
void* operator new(std::size_t n) {
  prescient::test::note_allocation();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  prescient::test::note_allocation();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
