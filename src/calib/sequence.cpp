#include "calib/sequence.h"

#include "calib/mov_sequence.h"
#include "calib/sim_dataset.h"
#include "core/error.h"
#include "input/input.h"

namespace serdp::calib {

std::unique_ptr<CalibSequence> OpenCalibSequence(const std::filesystem::path& input, const SequenceOptions& options) {
  options.Validate();
  input::InputOptions scan;
  scan.stereo = false;
  scan.decode = false;
  scan.topics = options.topics;
  // The input layer says what INPUT is (IoError when missing, InvalidArgument when unknown).
  const std::string kind = input::Open(input, scan)->kind();
  if (kind == "mov" || kind == "mcap" || kind == "bag") return std::make_unique<MovSequence>(input, options);
  return std::make_unique<SimDataset>(input);
}

void SequenceOptions::Validate() const {
  SERDP_CHECK_ARG(max_pair_dt_ns > 0, "max_pair_dt_ns must be positive, got ", max_pair_dt_ns);
}

}  // namespace serdp::calib
