#pragma once
// The fuzz harnesses: one function per libFuzzer target (scripts/fuzz, docs/reliability.md).
// Each feeds its bytes to every reader of one input kind. Contract under test: a reader
// returns or throws a serdp::Error; anything else (another exception, a crash, a sanitizer
// report, a hang) is a finding. The same functions replay the committed seed corpora and the
// regression inputs of earlier findings in the normal suite (fuzz/replay).
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace serdp::fuzz {

using Harness = int (*)(const uint8_t* data, size_t size);

int FuzzOculus(const uint8_t* data, size_t size);       // oculus parsers, raw and .oculus files
int FuzzBmsdi(const uint8_t* data, size_t size);        // SDI camera control, text commands, VANC
int FuzzCalibration(const uint8_t* data, size_t size);  // stereo / ROS / sonar-extrinsic / target YAML
int FuzzEurocCsv(const uint8_t* data, size_t size);     // camK/data.csv and sonar/pings.csv
int FuzzTrajectory(const uint8_t* data, size_t size);   // TUM, EuRoC, KITTI trajectory files
int FuzzMov(const uint8_t* data, size_t size);          // MOV/MP4 reading and GPMF sonar payloads

struct Target {
  std::string_view name;  // the executable is fuzz_<name>, the corpus tests/fuzz/corpus/<name>
  Harness fn;
};
inline constexpr Target kTargets[] = {
    {"oculus", FuzzOculus},      {"bmsdi", FuzzBmsdi},           {"calibration", FuzzCalibration},
    {"euroc_csv", FuzzEurocCsv}, {"trajectory", FuzzTrajectory}, {"mov", FuzzMov},
};

}  // namespace serdp::fuzz
