#include "test_util.h"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>  // program_invocation_short_name
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>
#include <thread>

#include "core/thread_priority.h"

namespace serdp::test {

std::filesystem::path SharedDataDir() {
  const char* env = std::getenv("SERDP_SHARED_DIR");
  std::filesystem::path p = env ? std::filesystem::path(env) / "data" : std::filesystem::path("../shared/data");
  if (std::filesystem::exists(p)) return p;
  return {};
}

bool SharedRequired() {
  const char* req = std::getenv("SERDP_REQUIRE_SHARED");
  const char* ci = std::getenv("CI");
  return (req && std::string(req) == "1") || (ci && std::string(ci) == "true");
}

double TestTimeScale() {
  if (const char* e = std::getenv("SERDP_TEST_TIME_SCALE")) {
    const double v = std::atof(e);
    if (v > 0) return v;
  }
#if defined(__SANITIZE_THREAD__)
  return 10.0;  // 5 starved the mapping of the real-time load test (39 of > 40 confident poses)
#elif defined(__SANITIZE_ADDRESS__)
  return 2.0;
#else
  return 1.0;
#endif
}

std::filesystem::path OptionalSharedFile(const std::string& relpath) {
  const auto dir = SharedDataDir();
  if (!dir.empty() && std::filesystem::exists(dir / relpath)) return dir / relpath;
  if (SharedRequired())
    ADD_FAILURE() << "shared data not found: " << relpath
                  << " (required: SERDP_REQUIRE_SHARED=1 or CI=true; expected in ../shared/data)";
  return {};
}

std::filesystem::path TempDir(const std::string& name) {
  const char* bin = std::getenv("SERDP_BINARY_DIR");
  std::filesystem::path base =
      bin ? std::filesystem::path(bin) / "Testing" / "tmp" : std::filesystem::temp_directory_path() / "serdp_tests";
  // One folder per executable, one per test in it: test names repeat across executables.
  base /= program_invocation_short_name;
  const auto* info = testing::UnitTest::GetInstance()->current_test_info();
  std::string leaf = info ? std::string(info->test_suite_name()) + "." + info->name() : std::string("tmp");
  if (!name.empty()) leaf += "." + name;
  for (auto& c : leaf)
    if (c == '/') c = '_';
  auto dir = base / leaf;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::filesystem::path ToolDir() {
  const char* bin = std::getenv("SERDP_BINARY_DIR");
  return bin ? std::filesystem::path(bin) / "bin" : std::filesystem::path("bin");
}

int RunCommand(const std::string& cmd, std::string* output) {
  FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buf{};
  std::string out;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  int status = pclose(pipe);
  if (output) *output = out;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

std::string ReadAll(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

double JsonNumber(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": ([-0-9.eE+]+)"))) return NAN;
  return std::stod(m[1]);
}

std::vector<std::vector<std::string>> ReadCsv(const std::filesystem::path& path) {
  std::ifstream f(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

pid_t ThreadId() { return static_cast<pid_t>(serdp::ThreadId()); }  // core/thread_priority.h

bool WaitUntilBlocked(pid_t tid) {
  // /proc/self/task/TID/syscall: the number of the system call the thread sleeps in, first.
  const auto file = std::filesystem::path("/proc/self/task") / std::to_string(tid) / "syscall";
  for (int i = 0; i < 30'000; ++i) {
    std::ifstream f(file);
    long nr = -1;
    if (f >> nr && nr == SYS_futex) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

bool CountingClock::WaitForPolls(int64_t n) const {
  for (int i = 0; i < 30'000; ++i) {
    if (polls() >= n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

}  // namespace serdp::test
