// A tiny test harness for target images (no Catch2, no heap, no printf):
// CHECK-style macros counting passes and failures, reported over semihosting
// as the plain closing line "N passed, M failed"; main returns the failures.
#pragma once

#include "semihost.h"

namespace bipose_target {

struct Tally {
  long passed = 0;
  long failed = 0;
};
inline Tally& tally() noexcept {
  static Tally t;
  return t;
}

inline void check(bool ok, const char* what, const char* file, int line) noexcept {
  if (ok) {
    ++tally().passed;
    return;
  }
  ++tally().failed;
  semihost_write0("FAILED: ");
  semihost_write0(what);
  semihost_write0(" at ");
  semihost_write0(file);
  semihost_write0(":");
  semihost_write_int(line);
  semihost_write0("\n");
}

inline int finish(const char* suite) noexcept {
  semihost_write0(suite);
  semihost_write0(": ");
  semihost_write_int(tally().passed);
  semihost_write0(" passed, ");
  semihost_write_int(tally().failed);
  semihost_write0(" failed\n");
  return tally().failed == 0 ? 0 : 1;
}

}  // namespace bipose_target

#define TARGET_CHECK(cond) ::bipose_target::check((cond), #cond, __FILE__, __LINE__)
