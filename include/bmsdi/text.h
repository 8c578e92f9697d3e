#pragma once
// Text form of camera-control commands, as used by bm_camctl (documented in docs/bmsdi.md):
//   name                 trigger a void parameter ("autofocus")
//   name=v[,v...]        assign (fixed16 as decimals, integers, bools on/off/true/false/1/0,
//                        strings verbatim, video-mode also as a DeckLink FourCC: video-mode=23ps)
//   name+=d[,d...]       offset (toggle a bool with a non-zero value)
//   name-=d[,d...]       offset by the negated values
// name is the kebab-case table name, an alias, or "category.parameter" ("0.0=0.5").
#include <cstdint>
#include <string>
#include <string_view>

#include "bmsdi/error.h"
#include "bmsdi/parameters.h"
#include "bmsdi/protocol.h"

namespace serdp::bmsdi {

// A command-line word that cannot be understood (unknown parameter, bad syntax, not a number).
// Distinct from InvalidArgument (understood but out of range): a serdp::InvalidArgument, so
// tools map it to a usage error (exit 2).
class SyntaxError : public detail::ErrorOf<serdp::InvalidArgument> {
 public:
  using ErrorOf::ErrorOf;
};

// "all" or 255 -> kBroadcast, else 0..254. Throws SyntaxError.
std::uint8_t ParseCamera(std::string_view text);
// Parses one command word into a message for destination. Throws SyntaxError or InvalidArgument.
Message ParseCommand(std::string_view word, std::uint8_t destination, const EncodeOptions& options = {});

// "4 0.1 autofocus assign", "255 8.1 gamma offset 0,-0.2998046875,-0.2998046875,0";
// destination 255 prints as "all"; unknown parameters as "unknown".
std::string FormatMessage(const Message& m);
// Values only, comma separated (fixed16 as exact decimals, strings quoted).
std::string FormatValues(const Message& m);
// One table row for --list: "0.0 focus fixed16 [0, 1] Focus: 0.0 = near, 1.0 = far".
std::string FormatParameter(const ParameterInfo& p);

}  // namespace serdp::bmsdi
