#include "cli.h"

#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>

#include "test_util.h"

namespace serdp::test::cli {

namespace fs = std::filesystem;

namespace {
std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
}  // namespace

Result Exec(const fs::path& scratch, const std::string& tool, const std::string& args) {
  const fs::path out = scratch / (tool + ".stdout"), err = scratch / (tool + ".stderr");
  Result r;
  // The subshell keeps the two streams apart (RunCommand folds the subshell's own stderr).
  // stdin from /dev/null unless args redirect it (the later redirection wins).
  r.code = RunCommand("( " + (ToolDir() / tool).string() + " </dev/null " + args + " >" + out.string() + " 2>" +
                      err.string() + " )");
  r.out = Slurp(out);
  r.err = Slurp(err);
  return r;
}

::testing::AssertionResult IsError(const Result& r, const std::string& tool, int code) {
  if (r.code != code)
    return ::testing::AssertionFailure() << "exit code " << r.code << ", expected " << code << "; stderr:\n" << r.err;
  const std::string prefix = tool + ": error: ";
  if (r.err.rfind(prefix, 0) != 0)
    return ::testing::AssertionFailure() << "stderr does not start with '" << prefix << "':\n" << r.err;
  if (r.err.find('\n') != r.err.size() - 1)
    return ::testing::AssertionFailure() << "stderr is not exactly one line:\n" << r.err;
  return ::testing::AssertionSuccess() << r.err;
}

::testing::AssertionResult IsHelp(const Result& r) {
  if (r.code != 0) return ::testing::AssertionFailure() << "--help exit code " << r.code << "; stderr:\n" << r.err;
  if (!r.err.empty()) return ::testing::AssertionFailure() << "--help wrote to stderr:\n" << r.err;
  if (r.out.find("--help") == std::string::npos)
    return ::testing::AssertionFailure() << "--help printed no usage on stdout:\n" << r.out;
  return ::testing::AssertionSuccess();
}

fs::path RandomFile(const fs::path& path, size_t bytes) {
  std::mt19937 rng(1234);
  std::ofstream f(path, std::ios::binary);
  for (size_t i = 0; i < bytes; ++i) f.put(static_cast<char>(rng() & 0xff));
  return path;
}

fs::path Unwritable(const fs::path& dir, const std::string& leaf) {
  std::ofstream(dir / "blocker") << "a file, not a folder\n";
  return dir / "blocker" / "sub" / leaf;
}

const fs::path& TinySimDataset() {
  static const fs::path dir = [] {
    // One per test executable (they run in parallel): named after it.
    const fs::path d = TempDir(fs::read_symlink("/proc/self/exe").filename().string() + "_tiny_sim_dataset");
    const int rc =
        RunCommand((ToolDir() / "serdp_sim").string() +
                   " --frames 3 --fps 10 --size 64x48 --sonar-rate 10 --beams 256 --no-ply -q -o " + d.string());
    EXPECT_EQ(rc, 0) << "serdp_sim could not write the fixture data set";
    return d;
  }();
  return dir;
}

}  // namespace serdp::test::cli
