#include <gtest/gtest.h>

#include <cstdio>

#include "core/logging.h"

// A gtest executable that skipped tests and failed none prints kSkipMarker; CTest's
// SKIP_REGULAR_EXPRESSION (serdp_add_test) then reports it as skipped, not passed. A failure
// is never hidden: the marker is only printed when every test that ran passed.
int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  serdp::InitLogging(serdp::LogOptions{.verbosity = 0});
  const int rc = RUN_ALL_TESTS();
  if (GTEST_FLAG_GET(list_tests)) return rc;
  const auto* u = testing::UnitTest::GetInstance();
  if (rc == 0 && u->test_to_run_count() == 0) {
    std::fprintf(stderr, "serdp-test: no test ran\n");
    return 1;
  }
  if (rc == 0 && u->skipped_test_count() > 0)
    std::printf("serdp-test: SKIPPED %d of %d tests (see [  SKIPPED ] above)\n", u->skipped_test_count(),
                u->test_to_run_count());
  return rc;
}
