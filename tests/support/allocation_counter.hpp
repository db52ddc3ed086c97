// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Counts heap allocations (the malloc family, which operator new uses) inside a scope.
///
/// Include in exactly one translation unit of a test executable. Without AddressSanitizer the
/// malloc family is interposed (glibc's __libc_* entry points; operator new calls malloc), so allocations
/// made by Eigen, the standard library or anything else are seen. Under ASan, which owns the
/// allocator, ASan's malloc hook counts every allocation instead.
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

#ifdef PRESCIENT_TEST_ASAN
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*)(const volatile void*, std::size_t),
                                                        void (*)(const volatile void*));
namespace prescient::test {
inline void asan_malloc_hook(const volatile void*, std::size_t) { note_allocation(); }
inline void asan_free_hook(const volatile void*) {}
inline const int asan_hooks_installed = __sanitizer_install_malloc_and_free_hooks(asan_malloc_hook, asan_free_hook);
}  // namespace prescient::test
#else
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
