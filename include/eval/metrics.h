#pragma once
// Absolute and relative pose error (translation part), computed the way evo computes
// evo_ape / evo_rpe so that the numbers agree (docs/eval.md lists the checked values).
#include <string>
#include <vector>

#include "eval/alignment.h"
#include "eval/association.h"
#include "eval/pose_track.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::eval {

struct ErrorStatistics {
  size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0, sse = 0;
  // std is the population standard deviation (numpy's default), median averages the two
  // middle values for an even count. Throws InvalidArgument on an empty input.
  static ErrorStatistics From(const std::vector<double>& errors);
};

struct ApeOptions {
  AlignMode align = AlignMode::kSe3;  // stereo is metric: SE(3) is the headline number
  AssociationOptions association;     // used when both tracks carry stamps
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct ApeResult {
  ErrorStatistics stats;
  Sim3 alignment;              // est -> ref; identity for kNone
  PoseTrack reference;         // associated reference poses
  PoseTrack estimate;          // associated estimate after alignment
  std::vector<double> errors;  // |p_est - p_ref| per pair, metres
};

// Associates (by stamps, or by index when a track has no stamps; then sizes must match),
// aligns the estimate's positions to the reference and measures position errors.
// Throws InvalidArgument when nothing associates or too few pairs remain for the alignment.
ApeResult ComputeApe(const PoseTrack& reference, const PoseTrack& estimate, const ApeOptions& options = {});

enum class DeltaUnit { kFrames, kMeters };
DeltaUnit ParseDeltaUnit(const std::string& name);  // "frames"/"f", "m"/"meters"
std::string ToString(DeltaUnit unit);

struct RpeOptions {
  double delta = 1.0;
  DeltaUnit unit = DeltaUnit::kFrames;
  // false: consecutive, non-overlapping pairs (evo's default); true: a pair from every pose.
  bool all_pairs = false;
  double rel_tol = 0.1;                // all_pairs with metres only: accept |path - delta| <= rel_tol * delta
  AlignMode align = AlignMode::kNone;  // only a sim3 scale changes RPE
  AssociationOptions association;
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct RpeResult {
  ErrorStatistics stats;
  std::vector<std::pair<size_t, size_t>> pairs;  // indices into the associated tracks
  std::vector<double> errors;                    // translation norm of each relative error, metres
  double scale = 1.0;                            // sim3 scale when aligned
};

// Pairs are chosen on the (associated) estimate's poses, as current evo does; the error of a
// pair is |trans((Q_i^-1 Q_j)^-1 (P_i^-1 P_j))|.
RpeResult ComputeRpe(const PoseTrack& reference, const PoseTrack& estimate, const RpeOptions& options);

// Associated copies of both tracks (evo order preserved).
void AssociateTracks(const PoseTrack& reference, const PoseTrack& estimate, const AssociationOptions& options,
                     PoseTrack* ref_out, PoseTrack* est_out);

}  // namespace serdp::eval
