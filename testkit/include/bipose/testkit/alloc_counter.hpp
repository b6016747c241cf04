// Counts every heap allocation in the process (global operator new in all its
// forms, and malloc/calloc/realloc where the sanitizers do not own them), so
// a test can assert that a call allocates nothing:
//
//   bipose_test::AllocationScope scope;
//   ... code under test ...
//   REQUIRE(scope.count() == 0);
#pragma once

#include <cstddef>

namespace bipose_test {

std::size_t allocation_count() noexcept;
/// True when malloc itself is hooked (false under ASan, which owns malloc).
bool malloc_hooked() noexcept;

class AllocationScope {
 public:
  AllocationScope() noexcept : start_(allocation_count()) {}
  std::size_t count() const noexcept { return allocation_count() - start_; }

 private:
  std::size_t start_;
};

}  // namespace bipose_test
