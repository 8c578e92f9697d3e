#include <gtest/gtest.h>

#include "core/logging.h"

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  serdp::InitLogging(serdp::LogOptions{.verbosity = 0});
  return RUN_ALL_TESTS();
}
