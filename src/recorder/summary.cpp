#include "recorder/summary.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/exit_codes.h"
#include "core/json.h"
#include "num.h"

namespace serdp::recorder {

std::string_view ToString(StopReason reason) {
  switch (reason) {
    case StopReason::kNone:
      return "none";
    case StopReason::kDuration:
      return "duration";
    case StopReason::kFrames:
      return "frames";
    case StopReason::kEndOfInput:
      return "end_of_input";
    case StopReason::kSignal:
      return "signal";
    case StopReason::kKey:
      return "key";
    case StopReason::kOperator:
      return "operator";
    case StopReason::kDiskLow:
      return "disk_low";
    case StopReason::kWriteError:
      return "write_error";
    case StopReason::kError:
      return "error";
  }
  return "none";
}

int StopExitCode(StopReason reason) {
  switch (reason) {
    case StopReason::kSignal:
      return exit_code::kInterrupted;
    case StopReason::kWriteError:
    case StopReason::kDiskLow:
      return exit_code::kIoError;
    case StopReason::kError:
      return exit_code::kFailure;
    default:
      return exit_code::kOk;
  }
}

int64_t RecorderSummary::sonar_drops() const {
  int64_t n = 0;
  for (const auto& [k, v] : drops)
    if (k.rfind("writer_sonar_", 0) == 0) n += v;
  return n;
}

using detail::Num;

std::string RecorderSummary::ToJson() const {
  std::ostringstream o;
  o << "{\n";
  o << "  \"file\": \"" << JsonEscape(file) << "\",\n";
  o << "  \"finalized\": " << (finalized ? "true" : "false") << ",\n";
  o << "  \"file_bytes\": " << file_bytes << ",\n";
  o << "  \"stop_reason\": \"" << ToString(stop_reason) << "\",\n";
  if (!error.empty()) o << "  \"error\": \"" << JsonEscape(error) << "\",\n";
  o << "  \"exit_code\": " << exit_code << ",\n";
  o << "  \"camera\": \"" << JsonEscape(camera) << "\",\n";
  o << "  \"stereo\": " << (stereo ? "true" : "false") << ",\n";
  o << "  \"duration_s\": " << Num(duration_s) << ",\n";
  o << "  \"samples_captured\": " << samples_captured << ",\n";
  o << "  \"frames\": {";
  for (size_t i = 0; i < track_names.size() && i < frames_written.size(); ++i)
    o << (i ? ", " : "") << "\"" << JsonEscape(track_names[i]) << "\": " << frames_written[i];
  o << "},\n";
  o << "  \"pings\": " << pings_written << ",\n";
  o << "  \"pings_received\": " << pings_received << ",\n";
  o << "  \"pings_not_recording\": " << pings_not_recording << ",\n";
  if (!ground_truth.empty())
    o << "  \"ground_truth\": \"" << JsonEscape(ground_truth) << "\",\n  \"ground_truth_poses\": " << ground_truth_poses
      << ",\n";
  o << "  \"max_pair_skew_ms\": " << Num(max_pair_skew_ms) << ",\n";
  o << "  \"drops\": {";
  bool first = true;
  for (const auto& [k, v] : drops) {
    o << (first ? "" : ", ") << "\"" << JsonEscape(k) << "\": " << v;
    first = false;
  }
  o << "},\n";
  o << "  \"sonar\": {\"connects\": " << sonar_connects << ", \"reconnects\": " << sonar_reconnects
    << ", \"disconnects\": " << sonar_disconnects << ", \"connect_failures\": " << sonar_connect_failures << "},\n";
  o << "  \"sonar_gaps\": [";
  for (size_t i = 0; i < sonar_gaps.size(); ++i) {
    const auto& g = sonar_gaps[i];
    o << (i ? ", " : "") << "{\"start_s\": " << Num(g.start_s) << ", \"end_s\": " << Num(g.end_s)
      << ", \"duration_s\": " << Num(g.end_s - g.start_s) << ", \"reason\": \"" << JsonEscape(g.reason) << "\"}";
  }
  o << "]\n}\n";
  return o.str();
}

}  // namespace serdp::recorder
