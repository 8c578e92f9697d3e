#pragma once
// The input kinds the opener knows, in the order it asks them. Each kind lives in its own
// file, which defines, in namespace serdp::input::kinds,
//   bool Accepts<Name>(const std::filesystem::path& input);   // cheap test: is it mine?
//   std::unique_ptr<Input> Open<Name>(const std::filesystem::path& input, const InputOptions&);
// Adding a kind is that file plus one X(...) line here.
#include <filesystem>
#include <memory>

#include "input/input.h"

#define SERDP_INPUT_KINDS(X) \
  X(Mov)                     \
  X(Mcap)                    \
  X(Bag)                     \
  X(Euroc)

namespace serdp::input::kinds {
#define SERDP_INPUT_DECLARE_KIND(Name)                    \
  bool Accepts##Name(const std::filesystem::path& input); \
  std::unique_ptr<Input> Open##Name(const std::filesystem::path& input, const InputOptions& options);
SERDP_INPUT_KINDS(SERDP_INPUT_DECLARE_KIND)
#undef SERDP_INPUT_DECLARE_KIND
}  // namespace serdp::input::kinds
