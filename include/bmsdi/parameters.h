#pragma once
// The parameter tables of the Blackmagic Camera Control Protocol (official category numbers:
// lens 0, video 1, audio 2, output 3, display 4, tally 5, reference 6, configuration 7, colour
// correction 8, media 10, PTZ 11, metadata 12) and typed, range-checked message builders.
//
// Everything is driven by one table (AllParameters()): {category, parameter, name, type, count,
// range}. ParamId names every entry; Assign/Offset/Trigger/AssignText build checked messages.
#include <cstdint>
#include <initializer_list>
#include <span>
#include <string_view>

#include "bmsdi/protocol.h"

namespace serdp::bmsdi {

// Semantic value kind (bool and void share wire type 0).
enum class ValueKind : std::uint8_t { kVoid, kBool, kInt8, kInt16, kInt32, kInt64, kString, kFixed16 };
DataType WireType(ValueKind kind);
const char* KindName(ValueKind kind);

// Per-element name and range, for parameters whose elements differ (e.g. white balance).
struct ElementInfo {
  const char* name;
  double min;
  double max;
};

struct ParameterInfo {
  std::uint8_t category;
  std::uint8_t parameter;
  const char* name;   // kebab-case, used by bm_camctl ("focus", "aperture-ordinal")
  const char* title;  // name in the official table ("Focus", "Aperture (ordinal)")
  ValueKind kind;
  std::uint8_t count;  // elements; for strings the maximum length in bytes; 0 for void
  double min;          // range of every element unless `elements` overrides it
  double max;
  const ElementInfo* elements;  // nullptr or `count` entries
  const char* meaning;          // short interpretation from the manual
  bool bit_field = false;

  double ElementMin(std::size_t i) const { return elements ? elements[i].min : min; }
  double ElementMax(std::size_t i) const { return elements ? elements[i].max : max; }
  const char* ElementName(std::size_t i) const { return elements ? elements[i].name : ""; }
  std::uint16_t id() const { return static_cast<std::uint16_t>(category << 8 | parameter); }
};

// (category << 8) | parameter.
enum class ParamId : std::uint16_t {
  // 0 Lens
  kFocus = 0x0000,
  kInstantaneousAutofocus = 0x0001,
  kApertureFStop = 0x0002,
  kApertureNormalised = 0x0003,
  kApertureOrdinal = 0x0004,
  kInstantaneousAutoAperture = 0x0005,
  kOpticalImageStabilisation = 0x0006,
  kAbsoluteZoomMm = 0x0007,
  kAbsoluteZoomNormalised = 0x0008,
  kContinuousZoomSpeed = 0x0009,
  // 1 Video
  kVideoMode = 0x0100,
  kSensorGain = 0x0101,
  kManualWhiteBalance = 0x0102,
  kSetAutoWhiteBalance = 0x0103,
  kRestoreAutoWhiteBalance = 0x0104,
  kExposureUs = 0x0105,
  kExposureOrdinal = 0x0106,
  kDynamicRangeMode = 0x0107,
  kVideoSharpeningLevel = 0x0108,
  kRecordingFormat = 0x0109,
  kAutoExposureMode = 0x010A,
  kShutterAngle = 0x010B,
  kShutterSpeed = 0x010C,
  kGainDb = 0x010D,
  kIso = 0x010E,
  kDisplayLut = 0x010F,
  kNdFilter = 0x0110,
  // 2 Audio
  kMicLevel = 0x0200,
  kHeadphoneLevel = 0x0201,
  kHeadphoneProgramMix = 0x0202,
  kSpeakerLevel = 0x0203,
  kAudioInputType = 0x0204,
  kAudioInputLevels = 0x0205,
  kPhantomPower = 0x0206,
  // 3 Output
  kOverlayEnables = 0x0300,
  kFrameGuidesStyle = 0x0301,
  kFrameGuidesOpacity = 0x0302,
  kOverlays = 0x0303,
  // 4 Display
  kDisplayBrightness = 0x0400,
  kExposureFocusTools = 0x0401,
  kZebraLevel = 0x0402,
  kPeakingLevel = 0x0403,
  kColorBars = 0x0404,
  kFocusAssist = 0x0405,
  kProgramReturnFeed = 0x0406,
  // 5 Tally
  kTallyBrightness = 0x0500,
  kFrontTallyBrightness = 0x0501,
  kRearTallyBrightness = 0x0502,
  // 6 Reference
  kReferenceSource = 0x0600,
  kReferenceOffset = 0x0601,
  // 7 Configuration
  kRealTimeClock = 0x0700,
  kSystemLanguage = 0x0701,
  kTimezone = 0x0702,
  kLocation = 0x0703,
  // 8 Colour correction
  kLiftAdjust = 0x0800,
  kGammaAdjust = 0x0801,
  kGainAdjust = 0x0802,
  kOffsetAdjust = 0x0803,
  kContrastAdjust = 0x0804,
  kLumaMix = 0x0805,
  kColorAdjust = 0x0806,
  kCorrectionResetDefault = 0x0807,
  // 10 Media
  kCodec = 0x0A00,
  kTransportMode = 0x0A01,
  kPlaybackControl = 0x0A02,
  kStillCapture = 0x0A03,
  // 11 PTZ control
  kPanTiltVelocity = 0x0B00,
  kMemoryPreset = 0x0B01,
  // 12 Metadata
  kReel = 0x0C00,
  kSceneTags = 0x0C01,
  kScene = 0x0C02,
  kTake = 0x0C03,
  kGoodTake = 0x0C04,
  kCameraId = 0x0C05,
  kCameraOperator = 0x0C06,
  kDirector = 0x0C07,
  kProjectName = 0x0C08,
  kLensType = 0x0C09,
  kLensIris = 0x0C0A,
  kLensFocalLength = 0x0C0B,
  kLensDistance = 0x0C0C,
  kLensFilter = 0x0C0D,
  kSlateMode = 0x0C0E,
};

// Category names: 0 "lens", 1 "video", ... 12 "metadata"; nullptr for unused numbers (9, 13+).
const char* CategoryName(std::uint8_t category);

// The whole table, ordered by (category, parameter).
std::span<const ParameterInfo> AllParameters();
// nullptr when unknown.
const ParameterInfo* FindParameter(std::uint8_t category, std::uint8_t parameter);
// By kebab-case name, alias ("autofocus", "ois", "exposure") or "category.parameter".
const ParameterInfo* FindParameter(std::string_view name);
// Throws InvalidArgument when id is not in the table.
const ParameterInfo& GetParameter(ParamId id);

// What to do with an assigned value outside the manual's range. The cameras clamp assigned
// values themselves, so clamping here is the default; kReject turns it into an error.
enum class RangePolicy : std::uint8_t { kClamp, kReject };

struct EncodeOptions {
  RangePolicy range_policy = RangePolicy::kClamp;  // default: clamp like the camera does
  void Validate() const;
};

// Typed builders for every table entry. All check the kind, the element count (assign: exactly
// `count`; offset: 1..count, missing trailing elements are 0), integrality for integer kinds, and
// the range; they throw InvalidArgument. Offsets are checked against the wire type only.
Message Assign(std::uint8_t destination, const ParameterInfo& p, std::span<const double> values,
               const EncodeOptions& options = {});
Message Assign(std::uint8_t destination, ParamId id, std::initializer_list<double> values,
               const EncodeOptions& options = {});
// Exact integers (int64 BCD location values exceed a double's 53 bits).
Message AssignInts(std::uint8_t destination, const ParameterInfo& p, std::span<const std::int64_t> values,
                   const EncodeOptions& options = {});
Message Offset(std::uint8_t destination, const ParameterInfo& p, std::span<const double> deltas);
Message Offset(std::uint8_t destination, ParamId id, std::initializer_list<double> deltas);
// Void parameters (autofocus, auto white balance, still capture, ...).
Message Trigger(std::uint8_t destination, ParamId id);
Message Trigger(std::uint8_t destination, const ParameterInfo& p);
// Bool parameters.
Message AssignBool(std::uint8_t destination, ParamId id, bool on);
Message Toggle(std::uint8_t destination, ParamId id);
// String parameters (UTF-8, at most `count` bytes).
Message AssignText(std::uint8_t destination, const ParameterInfo& p, std::string_view text);
Message AssignText(std::uint8_t destination, ParamId id, std::string_view text);

// Convenience helpers for the calls the recorder makes.
enum class AutoExposureMode : std::uint8_t { kManual = 0, kIris = 1, kShutter = 2, kIrisShutter = 3, kShutterIris = 4 };
enum class ReferenceSource : std::uint8_t { kInternal = 0, kProgram = 1, kExternal = 2 };
Message Focus(std::uint8_t dest, double focus);  // 0 near .. 1 far
Message FocusOffset(std::uint8_t dest, double delta);
Message InstantaneousAutofocus(std::uint8_t dest);
Message ApertureOrdinal(std::uint8_t dest, int ordinal);
Message ExposureUs(std::uint8_t dest, std::int32_t microseconds);
Message ExposureOrdinal(std::uint8_t dest, int ordinal);
Message SensorGain(std::uint8_t dest, int gain);  // 1, 2, 4, ... 128 (x)
Message SetAutoExposureMode(std::uint8_t dest, AutoExposureMode mode);
Message WhiteBalance(std::uint8_t dest, int kelvin, int tint = 0);
Message WhiteBalanceOffset(std::uint8_t dest, int delta_kelvin, int delta_tint = 0);
Message AutoWhiteBalance(std::uint8_t dest);
Message RestoreAutoWhiteBalance(std::uint8_t dest);
Message ShutterSpeed(std::uint8_t dest, int one_over_seconds);
Message SetReferenceSource(std::uint8_t dest, ReferenceSource source);
Message OverlayEnables(std::uint8_t dest, std::uint16_t bits);

// The parameter of a decoded message, or nullptr.
inline const ParameterInfo* Describe(const Message& m) { return FindParameter(m.category, m.parameter); }

}  // namespace serdp::bmsdi
