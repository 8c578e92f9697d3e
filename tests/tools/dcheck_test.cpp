// SERDP_DCHECK: active without NDEBUG (debug/asan/tsan presets), compiled out with it. Both
// forms are checked here whatever the preset, one per translation unit half.
#include <gtest/gtest.h>

#undef NDEBUG
#include "core/error_kinds.h"

namespace serdp {

// Defined in dcheck_off.cpp (compiled with NDEBUG): whether SERDP_DCHECK evaluated its condition.
bool DcheckEvaluatesWithNdebug();

namespace {

TEST(Dcheck, AbortsWithOneLineWhenActive) {
  EXPECT_DEATH(SERDP_DCHECK(1 + 1 == 3, "sum is ", 1 + 1),
               "internal error: SERDP_DCHECK\\(1 \\+ 1 == 3\\) failed: sum is 2");
  EXPECT_DEATH(SERDP_DCHECK(false), "SERDP_DCHECK\\(false\\) failed");
  int evaluated = 0;
  SERDP_DCHECK(++evaluated == 1);
  EXPECT_EQ(evaluated, 1);
}

TEST(Dcheck, CompiledOutWithNdebug) { EXPECT_FALSE(DcheckEvaluatesWithNdebug()); }

}  // namespace
}  // namespace serdp
