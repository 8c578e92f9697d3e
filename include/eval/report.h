// The trajectory evaluation that tools write into stats.json: SE(3)-aligned ATE (stereo is
// metric), Sim(3) ATE and scale, RPE per frame, path lengths.
#pragma once

#include <filesystem>
#include <string>

#include "core/trajectory.h"

namespace serdp::eval {

struct TrajectoryReport {
  bool ok = false;      // false: the evaluation could not be made (error says why)
  std::string json;     // a JSON object; {"gt": ..., "error": ...} when !ok
  std::string summary;  // one line for stderr
  std::string error;
};

// Never throws for an estimate that cannot be evaluated (too few poses, no time overlap):
// a run whose tracking was lost must still write its stats. A missing or malformed GT file
// throws (IoError / FormatError): tools check it before the run.
TrajectoryReport EvaluateTrajectory(const std::filesystem::path& gt_path, const Trajectory& estimate);

}  // namespace serdp::eval
