// The contract "value() and derivative() do not allocate" (signal.hpp, lti_plant.hpp), checked by
// counting heap allocations: see tests/control/no_allocation_test.cpp for the mechanism (malloc,
// calloc and realloc replaced in this executable; skipped under AddressSanitizer).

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

#include "plant/lti_plant.hpp"

namespace ptsim::plant {
namespace {

void start_counting() {
  g_allocations.store(0);
  g_counting.store(true);
}
long stop_counting() {
  g_counting.store(false);
  return g_allocations.load();
}

#ifdef PTSIM_NO_MALLOC_COUNTER
#define PTSIM_REQUIRE_COUNTER() GTEST_SKIP() << "allocation counter unavailable (sanitizer or libc)"
#else
#define PTSIM_REQUIRE_COUNTER() (void)0
#endif

TEST(NoAllocation, CounterSeesEigenAllocations) {
  PTSIM_REQUIRE_COUNTER();
  start_counting();
  Vector* v = new Vector(100);
  const long n = stop_counting();
  delete v;
  EXPECT_GE(n, 2);  // the object and its storage
}

TEST(NoAllocation, SignalValueAndPlantDerivativeDoNotAllocate) {
  PTSIM_REQUIRE_COUNTER();
  Matrix A(2, 2), B(2, 1);
  A << 0, 1, -1, 0;
  B << 0, 1;
  SignalSpec sine;
  sine.kind = SignalKind::sinusoid;
  sine.amplitude = Vector::Ones(1);
  sine.frequency = 5.0;
  SignalSpec noise;
  noise.kind = SignalKind::random;
  noise.amplitude = Vector::Constant(2, 0.1);
  noise.distribution = RandomDistribution::gaussian;
  LtiPlant matched(A, B, MappedSignal(B, Signal(sine, 1)));
  LtiPlant general(A, B, MappedSignal(Matrix::Identity(2, 2), Signal(noise, 2)));
  general.disturbance().prepare(2.0);
  const LtiPlant free(A, B, MappedSignal{});
  Vector x(2), u(1), dx(2), q(2);
  x << 0.3, -0.2;
  u << 1.5;
  double sink = 0.0;
  start_counting();
  for (int k = 0; k < 200; ++k) {
    const double t = k * 0.01;
    matched.derivative(t, x, u, dx);
    sink += dx.sum();
    general.derivative(t, x, u, dx);
    sink += dx.sum();
    free.derivative(t, x, u, dx);
    sink += dx.sum();
    general.disturbance_value(t, q);
    sink += q.sum() + general.disturbance().next_breakpoint(t);
  }
  const long n = stop_counting();
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace ptsim::plant
