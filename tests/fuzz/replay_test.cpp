// Every committed seed input and every regression input of an earlier fuzz finding, through
// the same harness the libFuzzer target runs (harness.h). A regression input crashed or
// aborted a reader before its fix; here it must come back as a clean return.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "harness.h"

namespace serdp::fuzz {
namespace {

namespace fs = std::filesystem;

fs::path FuzzDir() {
  const char* d = std::getenv("SERDP_FUZZ_DIR");
  return d ? fs::path(d) : fs::path("tests/fuzz");
}

std::vector<fs::path> Inputs(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
  return out;
}

std::vector<uint8_t> Read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class Replay : public ::testing::TestWithParam<Target> {};

TEST_P(Replay, SeedsAndRegressionsReturnCleanly) {
  const Target t = GetParam();
  const auto seeds = Inputs(FuzzDir() / "corpus" / std::string(t.name));
  ASSERT_FALSE(seeds.empty()) << "no seed corpus in " << (FuzzDir() / "corpus" / std::string(t.name));
  auto all = seeds;
  const auto regressions = Inputs(FuzzDir() / "regressions" / std::string(t.name));
  all.insert(all.end(), regressions.begin(), regressions.end());
  for (const auto& p : all) {
    const auto bytes = Read(p);
    EXPECT_EQ(t.fn(bytes.data(), bytes.size()), 0) << p;
  }
}

INSTANTIATE_TEST_SUITE_P(Targets, Replay, ::testing::ValuesIn(kTargets),
                         [](const ::testing::TestParamInfo<Target>& i) { return std::string(i.param.name); });

}  // namespace
}  // namespace serdp::fuzz
