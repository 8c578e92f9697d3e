#include "common/sibling.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "core/error.h"

namespace serdp::tools {

std::filesystem::path SiblingPath(const std::string& program) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot locate the running executable (/proc/self/exe): " + ec.message());
  return self.parent_path() / program;
}

void ExecSibling(const std::string& program, const std::vector<std::string>& args) {
  const std::filesystem::path path = SiblingPath(program);
  if (!std::filesystem::exists(path))
    throw Error(path.string() + " not found (benchmarks are built with SERDP_BUILD_BENCH=ON)");
  std::vector<std::string> words{program};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  std::fflush(stdout);
  std::fflush(stderr);
  execv(path.c_str(), argv.data());
  throw Error("cannot run " + path.string() + ": " + std::strerror(errno));
}

}  // namespace serdp::tools
