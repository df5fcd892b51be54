#include "tests/support/counting_new.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {
std::atomic<std::uint64_t> g_allocations{0};
}  // namespace

std::uint64_t gaitd::test::allocation_count() {
  return g_allocations.load(std::memory_order_relaxed);
}

namespace {
// Every test binary that counts first proves the counter counts: a zero that only means "not
// counting" must fail, not pass.
class CountingWorks final : public ::testing::Environment {
 public:
  void SetUp() override {
    const std::uint64_t before = gaitd::test::allocation_count();
    int* volatile p = new int(1);  // volatile: the pair must not be elided
    delete p;
    ASSERT_EQ(gaitd::test::allocation_count() - before, 1u) << "the counting operator new is not in use";
  }
};
[[maybe_unused]] ::testing::Environment* const kCountingWorks = ::testing::AddGlobalTestEnvironment(new CountingWorks);
}  // namespace

// The replacements live in the same translation unit as allocation_count(), so a test that calls it
// pulls them out of the static library.
void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  return operator new(size);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
