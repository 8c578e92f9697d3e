#include "common/run_tool.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>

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

namespace {
// "nan", "inf", "-infinity", ... : a number strtod reads, but not a finite one.
bool NonFinite(const std::string& word) {
  if (word.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(word.c_str(), &end);
  return end == word.c_str() + word.size() && !std::isfinite(v);
}

// Every value given to an option (lists split at ',' and ':') is checked once here, so no
// numeric option of any tool takes NaN or infinity (CLI11's Range lets NaN through).
void RejectNonFinite(const CLI::App& app) {
  for (const CLI::Option* opt : app.get_options()) {
    if (opt->get_positional() || opt->count() == 0) continue;
    for (const std::string& value : opt->results()) {
      std::string word;
      for (size_t i = 0; i <= value.size(); ++i) {
        if (i == value.size() || value[i] == ',' || value[i] == ':') {
          if (NonFinite(word))
            throw CLI::ValidationError(opt->get_name(), "must be a finite number, got '" + value + "'");
          word.clear();
        } else {
          word += value[i];
        }
      }
    }
  }
  for (const CLI::App* sub : app.get_subcommands()) RejectNonFinite(*sub);
}
}  // namespace

void Parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    app.exit(e);  // prints the help / version text on stdout
    throw;
  }
  RejectNonFinite(app);
}

int RunTool(std::string_view name, int argc, char** argv, const ToolMain& run) {
  auto fail = [name](std::string_view what, int code) {
    std::fflush(stdout);
    std::fprintf(stderr, "%s\n", ErrorLine(name, what).c_str());
    return code;
  };
  try {
    const int code = run(argc, argv);
    // Results on stdout that did not arrive (a full disk, a closed pipe) are not a success.
    if (std::fflush(stdout) != 0 || std::ferror(stdout) || std::cout.fail())
      return fail("writing the results to stdout failed", exit_code::kIoError);
    return code;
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
