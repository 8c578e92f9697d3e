#include "common/run_tool.h"

#include <cstdio>
#include <exception>

#include "core/error.h"
#include "core/exit_codes.h"

namespace serdp::tools {

std::string ErrorLine(std::string_view name, std::string_view what) {
  std::string line(name);
  line += ": error: ";
  for (char c : what) line += (c == '\n' || c == '\r') ? ' ' : c;
  while (!line.empty() && line.back() == ' ') line.pop_back();
  return line;
}

void Parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    app.exit(e);  // prints the help / version text on stdout
    throw;
  }
}

int RunTool(std::string_view name, int argc, char** argv, const ToolMain& run) {
  auto fail = [name](std::string_view what, int code) {
    std::fflush(stdout);
    std::fprintf(stderr, "%s\n", ErrorLine(name, what).c_str());
    return code;
  };
  try {
    return run(argc, argv);
  } catch (const CLI::Success&) {
    return exit_code::kOk;
  } catch (const CLI::ParseError& e) {
    return fail(std::string(e.what()) + " (see --help)", exit_code::kUsage);
  } catch (const std::exception& e) {
    return fail(e.what(), ExitCodeFor(e));
  } catch (...) {
    return fail("internal error: unknown exception", exit_code::kSoftware);
  }
}

}  // namespace serdp::tools
