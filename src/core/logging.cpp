#include "core/logging.h"

#include <spdlog/cfg/env.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace serdp {

void InitLogging(const LogOptions& options) {
  auto logger = spdlog::stderr_color_mt("serdp");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  spdlog::level::level_enum level = spdlog::level::info;
  if (options.verbosity < 0) level = spdlog::level::warn;
  if (options.verbosity == 1) level = spdlog::level::debug;
  if (options.verbosity >= 2) level = spdlog::level::trace;
  spdlog::set_level(level);
  spdlog::cfg::load_env_levels();
}

}  // namespace serdp
