#pragma once
// The tiny sim data-set fixture shared by the tests that need one (link serdp_test_sim; it
// needs serdp::sim, which the other tests do not link).
#include <filesystem>
#include <functional>
#include <string>

#include "test_util.h"

namespace serdp::sim {
struct DatasetOptions;
}

namespace serdp::test {

// A tiny serdp_sim data set, written once per process into TempDir(name): 320x240 cameras at
// 20 fps, 256 sonar beams at 20 Hz, 60 frames, no depth maps, no scene.ply, quiet; `configure`
// changes what the test needs.
const std::filesystem::path& SimDataset(const std::string& name,
                                        const std::function<void(sim::DatasetOptions&)>& configure = {});

}  // namespace serdp::test
