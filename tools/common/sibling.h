#pragma once
// Running another serdp executable that sits in the same folder as the running one (build/bin
// or the install's bin): a tool's --bench runs its benchmark from bench/ this way.
#include <filesystem>
#include <string>
#include <vector>

namespace serdp::tools {

// <folder of /proc/self/exe>/<program>.
std::filesystem::path SiblingPath(const std::string& program);

// Replaces this process with the sibling `program` run with `args` (argv[0] = program); stdout
// is flushed first. Returns only by throwing serdp::Error (not found / cannot be run).
[[noreturn]] void ExecSibling(const std::string& program, const std::vector<std::string>& args);

}  // namespace serdp::tools
