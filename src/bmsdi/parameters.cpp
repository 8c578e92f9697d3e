#include "bmsdi/parameters.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "bmsdi/error.h"

namespace serdp::bmsdi {
namespace {

using K = ValueKind;

constexpr double kI8Min = -128, kI8Max = 127;
constexpr double kI16Max = 32767;
constexpr double kI32Min = -2147483648.0, kI32Max = 2147483647.0;
constexpr double kI64Min = -9.2233720368547758e18, kI64Max = 9.2233720368547758e18;

// Per-element ranges (from the manual's "[i] = ..." columns).
constexpr ElementInfo kVideoModeElems[] = {
    {"frame-rate", 0, 127}, {"m-rate", 0, 1}, {"dimensions", 0, 11}, {"interlaced", 0, 1}, {"color-space", 0, 0}};
constexpr ElementInfo kWhiteBalanceElems[] = {{"temperature", 2500, 10000}, {"tint", -50, 50}};
constexpr ElementInfo kRecordingFormatElems[] = {{"file-fps", 0, kI16Max},
                                                 {"sensor-fps", 0, kI16Max},
                                                 {"width", 0, kI16Max},
                                                 {"height", 0, kI16Max},
                                                 {"flags", 0, kI16Max}};
constexpr ElementInfo kDisplayLutElems[] = {{"selected-lut", 0, 3}, {"enabled", 0, 1}};
constexpr ElementInfo kInputLevelsElems[] = {{"ch0", 0, 1}, {"ch1", 0, 1}};
constexpr ElementInfo kOverlaysElems[] = {{"frame-guides-style", 0, 8},
                                          {"frame-guide-opacity", 0, 100},
                                          {"safe-area-percent", 0, 100},
                                          {"grid-style", 0, 15}};
constexpr ElementInfo kFocusAssistElems[] = {{"method", 0, 1}, {"line-color", 0, 4}};
constexpr ElementInfo kRtcElems[] = {{"time-bcd", kI32Min, kI32Max}, {"date-bcd", kI32Min, kI32Max}};
constexpr ElementInfo kLocationElems[] = {{"latitude-bcd", kI64Min, kI64Max}, {"longitude-bcd", kI64Min, kI64Max}};
constexpr ElementInfo kLiftElems[] = {{"red", -2, 2}, {"green", -2, 2}, {"blue", -2, 2}, {"luma", -2, 2}};
constexpr ElementInfo kGammaElems[] = {{"red", -4, 4}, {"green", -4, 4}, {"blue", -4, 4}, {"luma", -4, 4}};
constexpr ElementInfo kGainElems[] = {{"red", 0, 16}, {"green", 0, 16}, {"blue", 0, 16}, {"luma", 0, 16}};
constexpr ElementInfo kOffsetElems[] = {{"red", -8, 8}, {"green", -8, 8}, {"blue", -8, 8}, {"luma", -8, 8}};
constexpr ElementInfo kContrastElems[] = {{"pivot", 0, 1}, {"adjust", 0, 2}};
constexpr ElementInfo kColorElems[] = {{"hue", -1, 1}, {"saturation", 0, 2}};
constexpr ElementInfo kCodecElems[] = {{"codec", 0, 3}, {"variant", 0, kI8Max}};
constexpr ElementInfo kTransportElems[] = {
    {"mode", 0, 2}, {"speed", kI8Min, kI8Max}, {"flags", 0, kI8Max}, {"slot1-medium", 0, 3}, {"slot2-medium", 0, 3}};
constexpr ElementInfo kPanTiltElems[] = {{"pan", -1, 1}, {"tilt", -1, 1}};
constexpr ElementInfo kPresetElems[] = {{"command", 0, 2}, {"slot", 0, 5}};
constexpr ElementInfo kSceneTagsElems[] = {{"scene-tag", -1, 6}, {"interior", 0, 1}, {"day", 0, 1}};
constexpr ElementInfo kTakeElems[] = {{"take-number", 1, 99}, {"take-tag", -1, 2}};

// clang-format off
constexpr ParameterInfo kTable[] = {
  // 0 Lens
  {0, 0, "focus", "Focus", K::kFixed16, 1, 0, 1, nullptr, "0.0 = near, 1.0 = far"},
  {0, 1, "instantaneous-autofocus", "Instantaneous autofocus", K::kVoid, 0, 0, 0, nullptr, "trigger autofocus"},
  {0, 2, "aperture-fstop", "Aperture (f-stop)", K::kFixed16, 1, -1, 16, nullptr, "aperture value AV, f-number = sqrt(2^AV)"},
  {0, 3, "aperture-normalised", "Aperture (normalised)", K::kFixed16, 1, 0, 1, nullptr, "0.0 = smallest, 1.0 = largest"},
  {0, 4, "aperture-ordinal", "Aperture (ordinal)", K::kInt16, 1, 0, kI16Max, nullptr, "steps through apertures 0 .. n"},
  {0, 5, "instantaneous-auto-aperture", "Instantaneous auto aperture", K::kVoid, 0, 0, 0, nullptr, "trigger auto aperture"},
  {0, 6, "optical-image-stabilisation", "Optical image stabilisation", K::kBool, 1, 0, 1, nullptr, "true = enabled"},
  {0, 7, "absolute-zoom-mm", "Set absolute zoom (mm)", K::kInt16, 1, 0, kI16Max, nullptr, "focal length in mm, 0 .. max"},
  {0, 8, "absolute-zoom-normalised", "Set absolute zoom (normalised)", K::kFixed16, 1, 0, 1, nullptr, "0.0 = wide, 1.0 = tele"},
  {0, 9, "continuous-zoom-speed", "Set continuous zoom (speed)", K::kFixed16, 1, -1, 1, nullptr, "-1.0 = wider fast, 0.0 = stop, +1.0 = tele fast"},
  // 1 Video
  {1, 0, "video-mode", "Video mode", K::kInt8, 5, 0, 127, kVideoModeElems, "frame rate, M-rate, dimensions, interlaced, colour space (0 = YUV)"},
  {1, 1, "sensor-gain", "Gain (sensor, up to Camera 4.9)", K::kInt8, 1, 1, 127, nullptr, "1x, 2x, 4x, 8x, 16x (newer: 32x, 64x; 128x does not fit int8, use 1.13)"},
  {1, 2, "white-balance", "Manual white balance", K::kInt16, 2, 0, 0, kWhiteBalanceElems, "colour temperature 2500-10000 K, tint -50..50"},
  {1, 3, "auto-white-balance", "Set auto WB", K::kVoid, 0, 0, 0, nullptr, "calculate and set auto white balance"},
  {1, 4, "restore-auto-white-balance", "Restore auto WB", K::kVoid, 0, 0, 0, nullptr, "use latest auto white balance"},
  {1, 5, "exposure-us", "Exposure (us)", K::kInt32, 1, 1, 42000, nullptr, "time in microseconds"},
  {1, 6, "exposure-ordinal", "Exposure (ordinal)", K::kInt16, 1, 0, kI16Max, nullptr, "steps through exposures 0 .. n"},
  {1, 7, "dynamic-range", "Dynamic range mode", K::kInt8, 1, 0, 2, nullptr, "0 = film, 1 = video, 2 = extended video"},
  {1, 8, "sharpening", "Video sharpening level", K::kInt8, 1, 0, 3, nullptr, "0 = off, 1 = low, 2 = medium, 3 = high"},
  {1, 9, "recording-format", "Recording format", K::kInt16, 5, 0, 0, kRecordingFormatElems, "file fps, sensor fps, width, height, flags (bit 4 = windowed)"},
  {1, 10, "auto-exposure-mode", "Set auto exposure mode", K::kInt8, 1, 0, 4, nullptr, "0 = manual, 1 = iris, 2 = shutter, 3 = iris+shutter, 4 = shutter+iris"},
  {1, 11, "shutter-angle", "Shutter angle", K::kInt32, 1, 100, 36000, nullptr, "degrees x 100"},
  {1, 12, "shutter-speed", "Shutter speed", K::kInt32, 1, 1, 5000, nullptr, "1/x seconds (50 = 1/50 s)"},
  {1, 13, "gain-db", "Gain (dB)", K::kInt8, 1, kI8Min, kI8Max, nullptr, "gain in decibel"},
  {1, 14, "iso", "ISO", K::kInt32, 1, 0, kI32Max, nullptr, "ISO value"},
  {1, 15, "display-lut", "Display LUT", K::kInt8, 2, 0, 0, kDisplayLutElems, "selected LUT (0 none, 1 custom, 2 film to video, 3 film to extended video), enabled"},
  {1, 16, "nd-filter", "ND filter stop", K::kFixed16, 1, 0, kFixed16Max, nullptr, "f-stop of the ND filter"},
  // 2 Audio
  {2, 0, "mic-level", "Mic level", K::kFixed16, 1, 0, 1, nullptr, "0.0 = minimum, 1.0 = maximum"},
  {2, 1, "headphone-level", "Headphone level", K::kFixed16, 1, 0, 1, nullptr, "0.0 = minimum, 1.0 = maximum"},
  {2, 2, "headphone-program-mix", "Headphone program mix", K::kFixed16, 1, 0, 1, nullptr, "0.0 = minimum, 1.0 = maximum"},
  {2, 3, "speaker-level", "Speaker level", K::kFixed16, 1, 0, 1, nullptr, "0.0 = minimum, 1.0 = maximum"},
  {2, 4, "audio-input-type", "Input type", K::kInt8, 1, 0, 3, nullptr, "0 = internal mic, 1 = line, 2 = low mic, 3 = high mic"},
  {2, 5, "audio-input-levels", "Input levels", K::kFixed16, 2, 0, 1, kInputLevelsElems, "ch0, ch1: 0.0 = minimum, 1.0 = maximum"},
  {2, 6, "phantom-power", "Phantom power", K::kBool, 1, 0, 1, nullptr, "true = powered"},
  // 3 Output
  {3, 0, "overlay-enables", "Overlay enables", K::kInt16, 1, 0, 65535, nullptr, "bit field: bit 0 = status, bit 1 = frame guides", true},
  {3, 1, "frame-guides-style", "Frame guides style (Camera 3.x)", K::kInt8, 1, 0, 8, nullptr, "0 = HDTV, 1 = 4:3, 2 = 2.4:1, 3 = 2.39:1, 4 = 2.35:1, 5 = 1.85:1, 6 = thirds"},
  {3, 2, "frame-guides-opacity", "Frame guides opacity (Camera 3.x)", K::kFixed16, 1, 0, 1, nullptr, "0.0 = transparent, 1.0 = opaque"},
  {3, 3, "overlays", "Overlays (Camera 4.0+)", K::kInt8, 4, 0, 0, kOverlaysElems, "frame guides style, guide opacity %, safe area %, grid bits (thirds, cross hairs, centre dot, horizon)"},
  // 4 Display
  {4, 0, "display-brightness", "Brightness", K::kFixed16, 1, 0, 1, nullptr, "0.0 = minimum, 1.0 = maximum"},
  {4, 1, "exposure-focus-tools", "Exposure and focus tools", K::kInt16, 1, 0, 65535, nullptr, "bit field: 0x1 = zebra, 0x2 = focus assist, 0x4 = false colour", true},
  {4, 2, "zebra-level", "Zebra level", K::kFixed16, 1, 0, 1, nullptr, "0.0 = minimum, 1.0 = maximum"},
  {4, 3, "peaking-level", "Peaking level", K::kFixed16, 1, 0, 1, nullptr, "0.0 = minimum, 1.0 = maximum"},
  {4, 4, "color-bars", "Colour bar enable", K::kInt8, 1, 0, 30, nullptr, "0 = off, 1-30 = on with timeout (s)"},
  {4, 5, "focus-assist", "Focus assist", K::kInt8, 2, 0, 0, kFocusAssistElems, "method (0 peak, 1 coloured lines), line colour (0 red, 1 green, 2 blue, 3 white, 4 black)"},
  {4, 6, "program-return-feed", "Program return feed enable", K::kInt8, 1, 0, 30, nullptr, "0 = off, 1-30 = on with timeout (s)"},
  // 5 Tally
  {5, 0, "tally-brightness", "Tally brightness", K::kFixed16, 1, 0, 1, nullptr, "front and rear: 0.0 = minimum, 1.0 = maximum"},
  {5, 1, "front-tally-brightness", "Front tally brightness", K::kFixed16, 1, 0, 1, nullptr, "0.0 = minimum, 1.0 = maximum"},
  {5, 2, "rear-tally-brightness", "Rear tally brightness", K::kFixed16, 1, 0, 1, nullptr, "0.0 = minimum, 1.0 = maximum"},
  // 6 Reference
  {6, 0, "reference-source", "Reference source", K::kInt8, 1, 0, 2, nullptr, "0 = internal, 1 = program, 2 = external"},
  {6, 1, "reference-offset", "Reference offset", K::kInt32, 1, kI32Min, kI32Max, nullptr, "+/- offset in pixels"},
  // 7 Configuration
  {7, 0, "real-time-clock", "Real time clock", K::kInt32, 2, 0, 0, kRtcElems, "BCD time HHMMSSFF, BCD date YYYYMMDD"},
  {7, 1, "system-language", "System language", K::kString, 2, 0, 0, nullptr, "ISO 639-1 two-letter code"},
  {7, 2, "timezone", "Timezone", K::kInt32, 1, kI32Min, kI32Max, nullptr, "minutes offset from UTC"},
  {7, 3, "location", "Location", K::kInt64, 2, 0, 0, kLocationElems, "BCD latitude, longitude (sDDDdddddddddddd)"},
  // 8 Colour correction
  {8, 0, "lift", "Lift adjust", K::kFixed16, 4, 0, 0, kLiftElems, "red, green, blue, luma; default 0.0"},
  {8, 1, "gamma", "Gamma adjust", K::kFixed16, 4, 0, 0, kGammaElems, "red, green, blue, luma; default 0.0"},
  {8, 2, "gain", "Gain adjust", K::kFixed16, 4, 0, 0, kGainElems, "red, green, blue, luma; default 1.0"},
  {8, 3, "offset", "Offset adjust", K::kFixed16, 4, 0, 0, kOffsetElems, "red, green, blue, luma; default 0.0"},
  {8, 4, "contrast", "Contrast adjust", K::kFixed16, 2, 0, 0, kContrastElems, "pivot 0..1 (default 0.5), adjust 0..2 (default 1.0)"},
  {8, 5, "luma-mix", "Luma mix", K::kFixed16, 1, 0, 1, nullptr, "default 1.0"},
  {8, 6, "color-adjust", "Colour adjust", K::kFixed16, 2, 0, 0, kColorElems, "hue -1..1 (default 0.0), saturation 0..2 (default 1.0)"},
  {8, 7, "correction-reset", "Correction reset default", K::kVoid, 0, 0, 0, nullptr, "reset colour correction to defaults"},
  // 10 Media
  {10, 0, "codec", "Codec", K::kInt8, 2, 0, 0, kCodecElems, "basic codec (0 CinemaDNG, 1 DNxHD, 2 ProRes, 3 Blackmagic RAW), variant"},
  {10, 1, "transport-mode", "Transport mode", K::kInt8, 5, 0, 0, kTransportElems, "mode (0 preview, 1 play, 2 record), speed, flags, slot 1/2 medium (0 CFast, 1 SD, 2 SSD, 3 USB)"},
  {10, 2, "playback-control", "Playback control", K::kInt8, 1, 0, 1, nullptr, "0 = previous clip, 1 = next clip"},
  {10, 3, "still-capture", "Still capture", K::kVoid, 0, 0, 0, nullptr, "capture a still"},
  // 11 PTZ control
  {11, 0, "pan-tilt-velocity", "Pan/tilt velocity", K::kFixed16, 2, 0, 0, kPanTiltElems, "pan, tilt: -1.0 = full speed left/down .. 1.0 = right/up"},
  {11, 1, "memory-preset", "Memory preset", K::kInt8, 2, 0, 0, kPresetElems, "command (0 reset, 1 store, 2 recall), slot 0..5"},
  // 12 Metadata
  {12, 0, "reel", "Reel", K::kInt16, 1, 0, 999, nullptr, "reel number"},
  {12, 1, "scene-tags", "Scene tags", K::kInt8, 3, 0, 0, kSceneTagsElems, "tag (-1 none, 0 WS, 1 CU, 2 MS, 3 BCU, 4 MCU, 5 ECU), 0 exterior / 1 interior, 0 night / 1 day"},
  {12, 2, "scene", "Scene", K::kString, 5, 0, 0, nullptr, "scene name, up to 5 bytes"},
  {12, 3, "take", "Take", K::kInt8, 2, 0, 0, kTakeElems, "take number 1..99, tag (-1 none, 0 PU, 1 VFX, 2 SER)"},
  {12, 4, "good-take", "Good take", K::kVoid, 0, 0, 0, nullptr, "mark good take"},
  {12, 5, "camera-id", "Camera ID", K::kString, 29, 0, 0, nullptr, "up to 29 bytes"},
  {12, 6, "camera-operator", "Camera operator", K::kString, 29, 0, 0, nullptr, "up to 29 bytes"},
  {12, 7, "director", "Director", K::kString, 28, 0, 0, nullptr, "up to 28 bytes"},
  {12, 8, "project-name", "Project name", K::kString, 29, 0, 0, nullptr, "up to 29 bytes"},
  {12, 9, "lens-type", "Lens type", K::kString, 56, 0, 0, nullptr, "up to 56 bytes"},
  {12, 10, "lens-iris", "Lens iris", K::kString, 20, 0, 0, nullptr, "up to 20 bytes"},
  {12, 11, "lens-focal-length", "Lens focal length", K::kString, 30, 0, 0, nullptr, "up to 30 bytes"},
  {12, 12, "lens-distance", "Lens distance", K::kString, 50, 0, 0, nullptr, "up to 50 bytes"},
  {12, 13, "lens-filter", "Lens filter", K::kString, 30, 0, 0, nullptr, "up to 30 bytes"},
  {12, 14, "slate-mode", "Slate mode", K::kInt8, 1, 0, 1, nullptr, "0 = recording, 1 = playback"},
};
// clang-format on

struct Alias {
  const char* alias;
  ParamId id;
};
constexpr Alias kAliases[] = {
    {"autofocus", ParamId::kInstantaneousAutofocus},
    {"auto-aperture", ParamId::kInstantaneousAutoAperture},
    {"ois", ParamId::kOpticalImageStabilisation},
    {"exposure", ParamId::kExposureUs},
    {"white-balance-temperature", ParamId::kManualWhiteBalance},
    {"auto-wb", ParamId::kSetAutoWhiteBalance},
    {"restore-wb", ParamId::kRestoreAutoWhiteBalance},
    {"zebra", ParamId::kZebraLevel},
    {"peaking", ParamId::kPeakingLevel},
    {"reference", ParamId::kReferenceSource},
    {"ordinal-aperture", ParamId::kApertureOrdinal},
    {"ordinal-exposure", ParamId::kExposureOrdinal},
    {"ordinal-shutter", ParamId::kExposureOrdinal},
};

constexpr const char* kCategories[] = {
    "lens",  "video", "audio", "output",  "display", "tally", "reference", "configuration", "colour-correction",
    nullptr, "media", "ptz",   "metadata"};

std::string IdString(const ParameterInfo& p) {
  return std::to_string(p.category) + "." + std::to_string(p.parameter) + " " + p.name;
}

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void CheckKind(const ParameterInfo& p, std::initializer_list<ValueKind> kinds, const char* what) {
  if (std::find(kinds.begin(), kinds.end(), p.kind) == kinds.end())
    throw InvalidArgument(IdString(p) + " is " + KindName(p.kind) + ": cannot " + what);
}

Message Base(std::uint8_t dest, const ParameterInfo& p, Operation op) {
  Message m;
  m.destination = dest;
  m.category = p.category;
  m.parameter = p.parameter;
  m.type = WireType(p.kind);
  m.operation = static_cast<std::uint8_t>(op);
  return m;
}

// Applies the range policy to one element.
double Ranged(const ParameterInfo& p, std::size_t i, double v, const EncodeOptions& options) {
  const double lo = p.ElementMin(i), hi = p.ElementMax(i);
  if (v >= lo && v <= hi) return v;
  if (options.range_policy == RangePolicy::kReject || std::isnan(v)) {
    std::string elem = p.ElementName(i)[0] ? std::string(" ") + p.ElementName(i) : std::string();
    throw InvalidArgument(IdString(p) + elem + " = " + Num(v) + " outside [" + Num(lo) + ", " + Num(hi) + "]");
  }
  return std::clamp(v, lo, hi);
}

std::int64_t ToInteger(const ParameterInfo& p, std::size_t i, double v) {
  if (!std::isfinite(v) || v != std::floor(v))
    throw InvalidArgument(IdString(p) + " element " + std::to_string(i) + " = " + Num(v) + " is not an integer");
  if (v < -9.2e18 || v > 9.2e18) throw InvalidArgument(IdString(p) + " value " + Num(v) + " out of range");
  return static_cast<std::int64_t>(v);
}

}  // namespace

DataType WireType(ValueKind kind) {
  switch (kind) {
    case K::kVoid:
    case K::kBool:
      return DataType::kVoidOrBool;
    case K::kInt8:
      return DataType::kInt8;
    case K::kInt16:
      return DataType::kInt16;
    case K::kInt32:
      return DataType::kInt32;
    case K::kInt64:
      return DataType::kInt64;
    case K::kString:
      return DataType::kString;
    case K::kFixed16:
      return DataType::kFixed16;
  }
  return DataType::kVoidOrBool;
}

const char* KindName(ValueKind kind) {
  switch (kind) {
    case K::kVoid:
      return "void";
    case K::kBool:
      return "bool";
    case K::kInt8:
      return "int8";
    case K::kInt16:
      return "int16";
    case K::kInt32:
      return "int32";
    case K::kInt64:
      return "int64";
    case K::kString:
      return "string";
    case K::kFixed16:
      return "fixed16";
  }
  return "?";
}

const char* CategoryName(std::uint8_t category) {
  return category < std::size(kCategories) ? kCategories[category] : nullptr;
}

std::span<const ParameterInfo> AllParameters() { return kTable; }

const ParameterInfo* FindParameter(std::uint8_t category, std::uint8_t parameter) {
  for (const auto& p : kTable)
    if (p.category == category && p.parameter == parameter) return &p;
  return nullptr;
}

const ParameterInfo* FindParameter(std::string_view name) {
  for (const auto& p : kTable)
    if (name == p.name) return &p;
  for (const auto& a : kAliases)
    if (name == a.alias) return &GetParameter(a.id);
  // "category.parameter"
  const auto dot = name.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 == name.size()) return nullptr;
  auto parse = [](std::string_view s, int* out) {
    if (s.size() > 3) return false;
    int v = 0;
    for (char c : s) {
      if (c < '0' || c > '9') return false;
      v = v * 10 + (c - '0');
    }
    *out = v;
    return v <= 255;
  };
  int c = 0, q = 0;
  if (!parse(name.substr(0, dot), &c) || !parse(name.substr(dot + 1), &q)) return nullptr;
  return FindParameter(static_cast<std::uint8_t>(c), static_cast<std::uint8_t>(q));
}

const ParameterInfo& GetParameter(ParamId id) {
  const auto raw = static_cast<std::uint16_t>(id);
  const ParameterInfo* p = FindParameter(static_cast<std::uint8_t>(raw >> 8), static_cast<std::uint8_t>(raw & 0xFF));
  if (!p) throw InvalidArgument("parameter id 0x" + std::to_string(raw) + " is not in the table");
  return *p;
}

void EncodeOptions::Validate() const {
  if (range_policy != RangePolicy::kClamp && range_policy != RangePolicy::kReject)
    throw InvalidArgument("EncodeOptions.range_policy must be kClamp or kReject");
}

Message Assign(std::uint8_t destination, const ParameterInfo& p, std::span<const double> values,
               const EncodeOptions& options) {
  options.Validate();
  CheckKind(p, {K::kBool, K::kInt8, K::kInt16, K::kInt32, K::kInt64, K::kFixed16}, "assign numbers");
  if (values.size() != p.count)
    throw InvalidArgument(IdString(p) + " takes " + std::to_string(p.count) + " value(s), got " +
                          std::to_string(values.size()));
  Message m = Base(destination, p, Operation::kAssign);
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (p.kind == K::kBool) {
      if (std::isnan(values[i])) throw InvalidArgument(IdString(p) + " bool value is NaN");
      m.ints.push_back(values[i] != 0.0 ? 1 : 0);  // manual: anything non-zero is true
    } else if (p.kind == K::kFixed16) {
      m.ints.push_back(ToFixed16(Ranged(p, i, values[i], options)));
    } else {
      std::int64_t v = ToInteger(p, i, Ranged(p, i, values[i], options));
      if (p.bit_field && v > kI16Max) v -= 65536;  // bit 15 set: same bits as an int16
      m.ints.push_back(v);
    }
  }
  ValidateMessage(m);
  return m;
}

Message Assign(std::uint8_t destination, ParamId id, std::initializer_list<double> values,
               const EncodeOptions& options) {
  return Assign(destination, GetParameter(id), std::span<const double>(values.begin(), values.size()), options);
}

Message AssignInts(std::uint8_t destination, const ParameterInfo& p, std::span<const std::int64_t> values,
                   const EncodeOptions& options) {
  options.Validate();
  CheckKind(p, {K::kBool, K::kInt8, K::kInt16, K::kInt32, K::kInt64}, "assign integers");
  if (values.size() != p.count)
    throw InvalidArgument(IdString(p) + " takes " + std::to_string(p.count) + " value(s), got " +
                          std::to_string(values.size()));
  Message m = Base(destination, p, Operation::kAssign);
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (p.kind == K::kBool) {
      m.ints.push_back(values[i] != 0 ? 1 : 0);
    } else if (p.kind == K::kInt64) {
      m.ints.push_back(values[i]);  // full-range BCD values; the double range would lose bits
    } else {
      auto v = static_cast<std::int64_t>(Ranged(p, i, static_cast<double>(values[i]), options));
      if (p.bit_field && v > kI16Max) v -= 65536;
      m.ints.push_back(v);
    }
  }
  ValidateMessage(m);
  return m;
}

Message Offset(std::uint8_t destination, const ParameterInfo& p, std::span<const double> deltas) {
  CheckKind(p, {K::kBool, K::kInt8, K::kInt16, K::kInt32, K::kInt64, K::kFixed16}, "offset");
  if (deltas.empty() || deltas.size() > p.count)
    throw InvalidArgument(IdString(p) + " offset takes 1.." + std::to_string(p.count) + " value(s), got " +
                          std::to_string(deltas.size()));
  Message m = Base(destination, p, Operation::kOffset);
  for (std::size_t i = 0; i < p.count; ++i) {
    const double d = i < deltas.size() ? deltas[i] : 0.0;
    if (p.kind == K::kBool) {
      if (std::isnan(d)) throw InvalidArgument(IdString(p) + " toggle value is NaN");
      m.ints.push_back(d != 0.0 ? 1 : 0);
    } else if (p.kind == K::kFixed16) {
      m.ints.push_back(ToFixed16(d));
    } else {
      m.ints.push_back(ToInteger(p, i, d));
    }
  }
  ValidateMessage(m);  // offsets must still fit the wire type
  return m;
}

Message Offset(std::uint8_t destination, ParamId id, std::initializer_list<double> deltas) {
  return Offset(destination, GetParameter(id), std::span<const double>(deltas.begin(), deltas.size()));
}

Message Trigger(std::uint8_t destination, const ParameterInfo& p) {
  CheckKind(p, {K::kVoid}, "trigger (not a void parameter)");
  return Base(destination, p, Operation::kAssign);
}

Message Trigger(std::uint8_t destination, ParamId id) { return Trigger(destination, GetParameter(id)); }

Message AssignBool(std::uint8_t destination, ParamId id, bool on) {
  const auto& p = GetParameter(id);
  CheckKind(p, {K::kBool}, "assign a bool");
  Message m = Base(destination, p, Operation::kAssign);
  m.ints.push_back(on ? 1 : 0);
  return m;
}

Message Toggle(std::uint8_t destination, ParamId id) {
  const auto& p = GetParameter(id);
  CheckKind(p, {K::kBool}, "toggle");
  Message m = Base(destination, p, Operation::kOffset);
  m.ints.push_back(1);
  return m;
}

Message AssignText(std::uint8_t destination, const ParameterInfo& p, std::string_view text) {
  CheckKind(p, {K::kString}, "assign text");
  if (text.size() > p.count)
    throw InvalidArgument(IdString(p) + " text is " + std::to_string(text.size()) + " bytes, at most " +
                          std::to_string(p.count));
  if (p.category == 7 && p.parameter == 1 && text.size() != 2)
    throw InvalidArgument(IdString(p) + " needs a two-letter ISO 639-1 code, got '" + std::string(text) + "'");
  Message m = Base(destination, p, Operation::kAssign);
  m.text = std::string(text);
  ValidateMessage(m);
  return m;
}

Message AssignText(std::uint8_t destination, ParamId id, std::string_view text) {
  return AssignText(destination, GetParameter(id), text);
}

Message Focus(std::uint8_t dest, double focus) { return Assign(dest, ParamId::kFocus, {focus}); }
Message FocusOffset(std::uint8_t dest, double delta) { return Offset(dest, ParamId::kFocus, {delta}); }
Message InstantaneousAutofocus(std::uint8_t dest) { return Trigger(dest, ParamId::kInstantaneousAutofocus); }
Message ApertureOrdinal(std::uint8_t dest, int ordinal) {
  return Assign(dest, ParamId::kApertureOrdinal, {static_cast<double>(ordinal)});
}
Message ExposureUs(std::uint8_t dest, std::int32_t microseconds) {
  return Assign(dest, ParamId::kExposureUs, {static_cast<double>(microseconds)});
}
Message ExposureOrdinal(std::uint8_t dest, int ordinal) {
  return Assign(dest, ParamId::kExposureOrdinal, {static_cast<double>(ordinal)});
}
Message SensorGain(std::uint8_t dest, int gain) {
  return Assign(dest, ParamId::kSensorGain, {static_cast<double>(gain)});
}
Message SetAutoExposureMode(std::uint8_t dest, AutoExposureMode mode) {
  return Assign(dest, ParamId::kAutoExposureMode, {static_cast<double>(mode)});
}
Message WhiteBalance(std::uint8_t dest, int kelvin, int tint) {
  return Assign(dest, ParamId::kManualWhiteBalance, {static_cast<double>(kelvin), static_cast<double>(tint)});
}
Message WhiteBalanceOffset(std::uint8_t dest, int delta_kelvin, int delta_tint) {
  return Offset(dest, ParamId::kManualWhiteBalance,
                {static_cast<double>(delta_kelvin), static_cast<double>(delta_tint)});
}
Message AutoWhiteBalance(std::uint8_t dest) { return Trigger(dest, ParamId::kSetAutoWhiteBalance); }
Message RestoreAutoWhiteBalance(std::uint8_t dest) { return Trigger(dest, ParamId::kRestoreAutoWhiteBalance); }
Message ShutterSpeed(std::uint8_t dest, int one_over_seconds) {
  return Assign(dest, ParamId::kShutterSpeed, {static_cast<double>(one_over_seconds)});
}
Message SetReferenceSource(std::uint8_t dest, ReferenceSource source) {
  return Assign(dest, ParamId::kReferenceSource, {static_cast<double>(source)});
}
Message OverlayEnables(std::uint8_t dest, std::uint16_t bits) {
  return Assign(dest, ParamId::kOverlayEnables, {static_cast<double>(bits)}, {RangePolicy::kReject});
}

}  // namespace serdp::bmsdi
