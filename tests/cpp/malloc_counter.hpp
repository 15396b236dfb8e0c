#pragma once
// Counts every heap allocation of the test executable that includes this header (include it
// in exactly one source file of the executable): operator new is replaced, and malloc,
// calloc and realloc (which Eigen's dynamic matrices use directly) are interposed over
// glibc's. Read g_allocations before and after the code that must not allocate, and start
// such a test with GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER().
//
// Under AddressSanitizer or ThreadSanitizer nothing is replaced: their runtimes own malloc
// and operator new (an interposed malloc would bypass their allocator and break their
// checks), so the allocation tests skip there, with that reason.
#include <atomic>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define GRASP_TOOL_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define GRASP_TOOL_TEST_SANITIZED 1
#endif
#endif

static std::atomic<long> g_allocations{0};

#if defined(GRASP_TOOL_TEST_SANITIZED) || !defined(__GLIBC__)
constexpr bool kMallocCounted = false;
#define GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER()                                          \
  GTEST_SKIP() << "no allocation counter: under ASan/TSan (or without glibc) the sanitizer " \
                  "runtime owns malloc and operator new, so they are not interposed"
#else
constexpr bool kMallocCounted = true;
#define GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER() static_cast<void>(0)

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  ++g_allocations;
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
// C++17 over-aligned new (fixed-size vectorisable Eigen types in containers).
void* operator new(std::size_t n, std::align_val_t a) {
  ++g_allocations;
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* malloc(std::size_t n) {
  ++g_allocations;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) {
  ++g_allocations;
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) {
  ++g_allocations;
  return __libc_realloc(p, n);
}
}
#endif
