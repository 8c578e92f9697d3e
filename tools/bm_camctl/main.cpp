// bm_camctl: build, decode and VANC-embed Blackmagic SDI camera-control packets.
// Contract (syntax, output, exit codes): docs/bmsdi.md.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include "bmsdi/bmsdi.h"
#include "common/run_tool.h"
#include "core/exit_codes.h"

namespace {

using namespace serdp;

std::string ReadAll(const std::string& arg) {
  if (arg != "-") return arg;
  return std::string(std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>());
}

// "0x1234ABCD 00000000 ..." -> words.
std::vector<std::uint32_t> ParseWords(const std::string& text) {
  std::vector<std::uint32_t> words;
  std::size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == ',') {
      ++i;
      continue;
    }
    std::size_t end = text.find_first_of(" \t\r\n,", i);
    if (end == std::string::npos) end = text.size();
    std::string tok = text.substr(i, end - i);
    if (tok.size() > 2 && tok[0] == '0' && (tok[1] == 'x' || tok[1] == 'X')) tok = tok.substr(2);
    if (tok.empty() || tok.size() > 8 || tok.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
      throw bmsdi::FormatError(
          "not a 32-bit hex word '" + text.substr(i, end - i) + "' at character " + std::to_string(i), i);
    words.push_back(static_cast<std::uint32_t>(std::stoul(tok, nullptr, 16)));
    i = end;
  }
  return words;
}

void PrintDecoded(const std::vector<std::uint8_t>& bytes) {
  const auto result = bmsdi::Decode(bytes);
  for (const auto& d : result.messages) std::printf("%s\n", bmsdi::FormatMessage(d.message).c_str());
  for (const auto& s : result.skipped)
    std::fprintf(stderr, "bm_camctl: skipped command %u (%u bytes) for camera %u at byte %zu\n", s.command_id, s.length,
                 s.destination, s.offset);
}

int Run(int argc, char** argv) {
  CLI::App app{"bm_camctl: Blackmagic SDI camera-control packets (docs/bmsdi.md)"};
  std::string camera = "all";
  std::vector<std::string> commands;
  std::string decode, decode_vanc;
  bool hex = false, vanc = false, list = false, clamp = false, quiet = false;
  int width = 1920;
  app.add_option("--camera,-c", camera, "destination camera 0..254, or 'all' / 255 (broadcast)")->capture_default_str();
  app.add_flag("--hex", hex, "print the packet group as hex bytes on one line (default)");
  app.add_flag("--vanc", vanc, "print the v210 words of VANC line 16 carrying the packet group");
  app.add_option("--width", width, "line width in pixels for --vanc / --decode-vanc")
      ->check(CLI::Range(6, 8192))
      ->capture_default_str();
  app.add_option("--decode", decode, "decode hex bytes (or '-' for stdin), one line per message");
  app.add_option("--decode-vanc", decode_vanc,
                 "extract, verify and decode a v210 line given as hex words ('-' = stdin)");
  app.add_flag("--list", list, "print every known parameter");
  app.add_flag("--clamp", clamp, "clamp out-of-range assignments like the camera does (default: reject, exit 65)");
  app.add_flag("-q,--quiet", quiet, "accepted like every tool's -q: bm_camctl logs nothing, results stay on stdout");
  app.add_option("commands", commands, "name | name=v[,v..] | name+=d[,d..] | name-=d[,d..]");
  tools::Parse(app, argc, argv);

  const int modes =
      (list ? 1 : 0) + (!decode.empty() ? 1 : 0) + (!decode_vanc.empty() ? 1 : 0) + (!commands.empty() ? 1 : 0);
  if (modes != 1) throw InvalidArgument("give exactly one of: commands, --decode, --decode-vanc, --list (see --help)");
  if (hex && vanc) throw InvalidArgument("--hex and --vanc are exclusive");
  bmsdi::VancOptions vanc_options;
  vanc_options.line_width = width;

  vanc_options.Validate();
  if (list) {
    for (const auto& p : bmsdi::AllParameters()) std::printf("%s\n", bmsdi::FormatParameter(p).c_str());
    return exit_code::kOk;
  }
  if (!decode.empty()) {
    PrintDecoded(bmsdi::ParseHex(ReadAll(decode)));
    return exit_code::kOk;
  }
  if (!decode_vanc.empty()) {
    PrintDecoded(bmsdi::DecodeVancLine(ParseWords(ReadAll(decode_vanc)), vanc_options));
    return exit_code::kOk;
  }
  const std::uint8_t dest = bmsdi::ParseCamera(camera);
  bmsdi::EncodeOptions options;
  options.range_policy = clamp ? bmsdi::RangePolicy::kClamp : bmsdi::RangePolicy::kReject;
  bmsdi::PacketGroup group;
  for (const auto& c : commands) group.Add(bmsdi::ParseCommand(c, dest, options));
  if (vanc) {
    const auto words = bmsdi::EncodeVancLine(group.bytes(), vanc_options);
    std::string line;
    char buf[16];
    for (std::size_t i = 0; i < words.size(); ++i) {
      std::snprintf(buf, sizeof buf, i ? " %08X" : "%08X", words[i]);
      line += buf;
    }
    std::printf("%s\n", line.c_str());
  } else {
    std::printf("%s\n", bmsdi::ToHex(group.bytes()).c_str());
  }
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("bm_camctl", argc, argv, Run); }
