#include "ros_test_util.h"

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include "core/calibration_io.h"
#include "core/sonar_geometry.h"
#include "core/time.h"
#include "input/input.h"
#include "sim/dataset.h"
#include "test_util.h"
#include "test_util_sim.h"
#include "videoencoder/writer.h"

namespace serdp::test {
namespace fs = std::filesystem;

const SimMov& MakeSimMov(const std::string& name, int frames) {
  static std::mutex mutex;
  static std::map<std::string, SimMov> made;
  std::lock_guard lock(mutex);
  if (auto it = made.find(name); it != made.end()) return it->second;
  const fs::path data =
      SimDataset("ros_sim_" + std::to_string(frames), [&](sim::DatasetOptions& o) { o.frames = frames; });
  auto in = input::Open(data);
  const auto calib = in->Calibration();
  SimMov m;
  m.path = TempDir(name) / (name + ".mov");
  m.wall_epoch_ns = 1'765'000'000'000'000'000LL;
  videoencoder::WriterOptions o;
  o.video = {{"left", calib->left.width, calib->left.height, 20, ""},
             {"right", calib->left.width, calib->left.height, 20, ""}};
  o.wall_epoch_ns = m.wall_epoch_ns;
  o.start_time = Timestamp(1'000'000'000);  // the sim data set's frame 0
  const fs::path calib_file = m.path.parent_path() / (name + ".calibration.yaml");
  WriteStereoCalibration(calib_file, *calib);
  {
    std::ifstream f(calib_file);
    std::stringstream ss;
    ss << f.rdbuf();
    o.calibration = ss.str();
  }
  if (auto e = in->Extrinsic()) WriteSonarExtrinsic(m.path.parent_path() / (name + ".sonar_extrinsic.yaml"), *e);
  {
    ManualClock clock{Timestamp(1'000'000'000)};
    o.clock = &clock;
    videoencoder::MovWriter w(m.path, o);
    while (auto s = in->Next()) {
      if (auto* f = std::get_if<input::Frame>(&*s)) {
        EXPECT_TRUE(w.AddVideoFrame(0, f->t, f->left));
        EXPECT_TRUE(w.AddVideoFrame(1, f->t_right, f->right));
        ++m.frames;
      } else {
        auto& p = std::get<input::Ping>(*s);
        EXPECT_TRUE(w.AddSonar(p.t, p.bytes));
        ++m.pings;
      }
    }
    w.Close();
  }
  return made.emplace(name, m).first->second;
}

fs::path NpmDir() {
  const char* bin = std::getenv("SERDP_BINARY_DIR");
  return fs::path(bin ? bin : ".") / "npm";
}

std::vector<std::vector<std::string>> RunMcapCheck(const fs::path& mcap, const fs::path& outdir, std::string* error) {
  const char* src = std::getenv("SERDP_SOURCE_DIR");
  const fs::path script = fs::path(src ? src : ".") / "tests/ros/mcap_check.mjs";
  std::string out;
  const int rc = RunCommand("SERDP_NPM_DIR='" + fs::absolute(NpmDir()).string() + "' node '" + script.string() + "' '" +
                                mcap.string() + "' '" + outdir.string() + "' 2>&1",
                            &out);
  std::vector<std::vector<std::string>> lines;
  if (rc != 0) {
    *error = "node mcap_check.mjs exited " + std::to_string(rc) + ": " + out;
    return lines;
  }
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    std::istringstream ls(line);
    std::vector<std::string> words;
    for (std::string w; ls >> w;) words.push_back(w);
    if (!words.empty()) lines.push_back(words);
  }
  return lines;
}

}  // namespace serdp::test
