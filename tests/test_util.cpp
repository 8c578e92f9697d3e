#include "test_util.h"

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace serdp::test {

std::filesystem::path SharedDataDir() {
  const char* env = std::getenv("SERDP_SHARED_DIR");
  std::filesystem::path p = env ? std::filesystem::path(env) / "data" : std::filesystem::path("../shared/data");
  if (std::filesystem::exists(p)) return p;
  return {};
}

std::filesystem::path TempDir(const std::string& name) {
  const char* bin = std::getenv("SERDP_BINARY_DIR");
  std::filesystem::path base =
      bin ? std::filesystem::path(bin) / "Testing" / "tmp" : std::filesystem::temp_directory_path() / "serdp_tests";
  const auto* info = testing::UnitTest::GetInstance()->current_test_info();
  std::string leaf = name;
  if (leaf.empty() && info) leaf = std::string(info->test_suite_name()) + "." + info->name();
  if (leaf.empty()) leaf = "tmp";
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

}  // namespace serdp::test
