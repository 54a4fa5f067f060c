#pragma once
// Counts heap allocations, for tests of "does not allocate" contracts. Eigen allocates through
// std::malloc (aligned_malloc) and libstdc++'s operator new calls malloc, so replacing malloc,
// calloc and realloc in the test executable (the dynamic linker resolves every library's calls to
// the executable's definitions) sees both; glibc's __libc_* entry points do the work. Under
// AddressSanitizer, which owns malloc, the replacement is compiled out and the tests skip
// (PTSIM_REQUIRE_COUNTER). Include this header in exactly one source file of a test executable:
// it defines malloc.
#include <cstdlib>  // first: defines __GLIBC__

#include <atomic>
#include <cstddef>

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PTSIM_NO_MALLOC_COUNTER 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || !defined(__GLIBC__)
#define PTSIM_NO_MALLOC_COUNTER 1
#endif

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

#ifndef PTSIM_NO_MALLOC_COUNTER
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
}
namespace {
inline void count_allocation() {
  if (g_counting.load(std::memory_order_relaxed))
    g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace
extern "C" {
void* malloc(std::size_t size) noexcept {
  count_allocation();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  count_allocation();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  count_allocation();
  return __libc_realloc(p, size);
}
}
#endif

#include <gtest/gtest.h>

namespace ptsim::testing {

inline void start_counting() {
  g_allocations.store(0);
  g_counting.store(true);
}
inline long stop_counting() {
  g_counting.store(false);
  return g_allocations.load();
}

}  // namespace ptsim::testing

#ifdef PTSIM_NO_MALLOC_COUNTER
#define PTSIM_REQUIRE_COUNTER() GTEST_SKIP() << "allocation counter unavailable (sanitizer or libc)"
#else
#define PTSIM_REQUIRE_COUNTER() (void)0
#endif

#include <Eigen/Dense>

// Positive control, run in every executable that counts: the counter sees an Eigen allocation
// (otherwise a zero count would prove nothing).
TEST(AllocationCounter, SeesEigenAllocations) {
  PTSIM_REQUIRE_COUNTER();
  ptsim::testing::start_counting();
  auto* v = new Eigen::VectorXd(100);
  const long n = ptsim::testing::stop_counting();
  delete v;
  EXPECT_GE(n, 2);  // the object and its storage
}
