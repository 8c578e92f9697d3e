#pragma once
// Timestamp association of two pose tracks with evo's semantics (evo/core/sync.py):
// the shorter track's stamps are matched to their nearest stamp in the longer one (kept when
// |dt| <= max_diff), then the matched stamps of the longer track are matched back to the
// shorter one. With equal lengths the first track counts as the longer one.
#include <cstddef>
#include <utility>
#include <vector>

namespace serdp {
class YamlWriter;
}

namespace serdp::eval {

struct AssociationOptions {
  double max_diff = 0.01;  // seconds; evo's --t_max_diff default
  double offset = 0.0;     // seconds added to the second track's stamps (evo --t_offset)
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml   // max_diff >= 0 and finite offset
};

// Index pairs (index into stamps_1, index into stamps_2), in evo's output order.
// Empty when nothing matches.
std::vector<std::pair<size_t, size_t>> AssociateStamps(const std::vector<double>& stamps_1,
                                                       const std::vector<double>& stamps_2,
                                                       const AssociationOptions& options = {});

}  // namespace serdp::eval
