// The tiny sim data-set fixture of test_util_sim.h (a library of its own: it needs serdp::sim).
#include <map>
#include <mutex>

#include "sim/dataset.h"
#include "test_util_sim.h"

namespace serdp::test {

const std::filesystem::path& SimDataset(const std::string& name,
                                        const std::function<void(sim::DatasetOptions&)>& configure) {
  static std::mutex mutex;
  static std::map<std::string, std::filesystem::path> written;
  std::lock_guard lock(mutex);
  auto it = written.find(name);
  if (it != written.end()) return it->second;
  const std::filesystem::path dir = TempDir(name);
  sim::DatasetOptions o;
  o.head.cameras.width = 320;
  o.head.cameras.height = 240;
  o.head.cameras.fps = 20;
  o.head.sonar.beams = 256;
  o.head.sonar_rate = 20;
  o.frames = 60;
  o.write_depth = false;
  o.write_ply = false;
  o.quiet = true;
  if (configure) configure(o);
  sim::WriteDataset(o, dir);
  return written.emplace(name, dir).first->second;
}

}  // namespace serdp::test
