// serdp_recorder --slam: the stereo LSD-SLAM on the capture stream, in process. The SLAM thread
// takes the newest pair whenever it is free; the pairs it did not take are skipped for SLAM
// only (counted), never for the file. The pages get the trajectory (every second) and the
// keyframe cloud (every few seconds) for their 3D view; at the end X.trajectory.tum and
// X.cloud.ply are written beside X.mov.
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

#include "core/calibration_io.h"
#include "core/json.h"
#include "core/trajectory.h"
#include "impl.h"
#include "lsdslam/point_cloud.h"
#include "lsdslam/stereo/stereo_slam.h"
#include "recorder/options.h"
#include "recorder/recorder.h"

namespace serdp::station {

namespace fs = std::filesystem;
using SteadyTime = std::chrono::steady_clock;

namespace {

// "x,y,z,..." as a JSON array of floats at millimetre precision (small enough to push often).
void Positions(JsonWriter& j, const std::vector<Eigen::Vector3f>& p) {
  j.BeginArray();
  for (const auto& v : p)
    j.Value(std::round(v.x() * 1000) / 1000)
        .Value(std::round(v.y() * 1000) / 1000)
        .Value(std::round(v.z() * 1000) / 1000);
  j.EndArray();
}

}  // namespace

void SlamMembers(JsonWriter& j, const lsdslam::stereo::StereoSlam& slam, bool cloud) {
  const Trajectory traj = slam.GetTrajectory();
  std::vector<Eigen::Vector3f> p;
  p.reserve(traj.size());
  for (const auto& q : traj) p.push_back(q.p.cast<float>());
  j.Member("dropped_by_slam", static_cast<int64_t>(slam.timing().slam.frames_dropped));
  j.Member("health", lsdslam::ToString(slam.GetHealth().verdict));  // skipped pairs count as gaps
  j.Member("poses", static_cast<int64_t>(traj.size())).Key("trajectory");
  Positions(j, p);
  if (!traj.empty()) j.Member("last_t", traj.back().t);
  if (cloud) {
    const lsdslam::PointCloud c = slam.GetPointCloud();
    const size_t step = std::max<size_t>(1, c.size() / 20000);  // at most ~20k points per push
    std::vector<Eigen::Vector3f> pts;
    for (size_t i = 0; i < c.size(); i += step) pts.emplace_back(c[i].x, c[i].y, c[i].z);
    j.Member("cloud_points", static_cast<int64_t>(c.size())).Key("cloud");
    Positions(j, pts);
  }
}

struct LiveSlam::Impl {
  Station::Impl& st;
  std::thread thread;
  std::mutex mutex;
  std::condition_variable cv;
  bool stop = false, finished = false;
  std::unique_ptr<lsdslam::stereo::StereoSlam> slam;
  std::string file;  // the recording's .mov
  int64_t record_start_ns = 0;
  std::atomic<int64_t> fed{0}, skipped{0}, dropped{0}, poses{0};  // read by Station::stats()
  int64_t last_sequence = -1;
  std::string error;
  std::unique_ptr<LiveFusion> fusion;  // --fuse

  explicit Impl(Station::Impl& s) : st(s) {}

  bool Wait(std::chrono::milliseconds d) {
    std::unique_lock l(mutex);
    cv.wait_for(l, d, [this] { return stop; });
    return !stop;
  }

  // The SLAM starts with the recording (its time zero is the file's) once a calibration exists.
  bool Open() {
    const recorder::LiveStatus s = st.rec.Status();
    if (!s.recording || s.file.empty() || s.cameras != 2) return false;
    fs::path calib = st.opt.slam_calib;
    if (calib.empty()) calib = recorder::CalibrationPath(s.file);
    if (!fs::exists(calib)) return false;
    lsdslam::stereo::StereoSlamOptions so;
    so.slam.threaded = true;
    so.slam.block_until_mapped = false;  // real time: a frame that finds the mapping busy is dropped
    slam = std::make_unique<lsdslam::stereo::StereoSlam>(LoadStereoCalibration(calib.string()), so);
    file = s.file;
    record_start_ns = s.record_start_ns;
    spdlog::info("station: SLAM on the live pairs ({} from {})", s.file, calib.string());
    if (st.opt.fuse) {
      const fs::path ex =
          st.opt.fuse_extrinsic.empty() ? recorder::SonarExtrinsicPath(s.file) : fs::path(st.opt.fuse_extrinsic);
      if (fs::exists(ex))
        fusion = std::make_unique<LiveFusion>(st, s.file, s.record_start_ns, ex, st.opt.fuse_voxel_m);
      else
        spdlog::warn("station: --fuse: no camera-to-sonar extrinsic {}: recording without fusion", ex.string());
    }
    return true;
  }

  void Publish(bool cloud) {
    JsonWriter j(6);
    j.BeginObject().Member("type", "slam").Member("fed", fed.load()).Member("skipped", skipped.load());
    SlamMembers(j, *slam, cloud);
    j.EndObject();
    st.Broadcast({std::make_shared<const std::string>(j.str()), false});
  }

  void Loop() {
    ::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);  // capture first
    try {
      while (!slam) {
        if (!Wait(std::chrono::milliseconds(200))) return;
        Open();
      }
      auto next_publish = SteadyTime::now(), next_cloud = SteadyTime::now();
      while (Wait(std::chrono::milliseconds(5))) {
        Timestamp t;
        int64_t seq = 0;
        const std::vector<cv::Mat> frames = st.rec.LatestFrames(&t, &seq);
        if (seq != last_sequence && frames.size() == 2 && t.ns >= record_start_ns) {
          if (last_sequence >= 0 && seq > last_sequence + 1) {
            const int64_t gap = seq - last_sequence - 1;
            skipped += gap;
            slam->NoteSkippedFrames(static_cast<int>(std::min<int64_t>(gap, 1 << 20)));  // a gap for the health
          }
          last_sequence = seq;
          slam->ProcessFrame(static_cast<double>(t.ns - record_start_ns) * 1e-9, frames[0], frames[1]);
          ++fed;
          if (fusion) fusion->SetTrajectory(slam->GetTrajectory());
        }
        const auto now = SteadyTime::now();
        if (now >= next_publish && st.clients.load() > 0) {
          const bool cloud = now >= next_cloud;
          Publish(cloud);
          next_publish = now + std::chrono::seconds(1);
          if (cloud) next_cloud = now + std::chrono::seconds(4);
        }
      }
    } catch (const std::exception& e) {  // SLAM failing never stops the recording
      error = e.what();
      spdlog::error("station: SLAM stopped: {}", e.what());
    }
  }
};

LiveSlam::LiveSlam(Station::Impl& station) : impl_(std::make_unique<Impl>(station)) {
  impl_->thread = std::thread([this] { impl_->Loop(); });
}

LiveSlam::~LiveSlam() { Finish(); }

void LiveSlam::AddStats(StationStats* s) const {
  s->slam_pairs_fed = impl_->fed.load();
  s->slam_pairs_skipped = impl_->skipped.load();
  s->slam_frames_dropped = impl_->dropped.load();
  s->slam_poses = impl_->poses.load();
}

void LiveSlam::Finish() {
  Impl& m = *impl_;
  {
    std::lock_guard l(m.mutex);
    if (m.finished) return;
    m.finished = true;
    m.stop = true;
  }
  m.cv.notify_all();
  m.thread.join();
  if (!m.slam) {
    spdlog::warn("station: SLAM never started (no recording, no stereo pair or no calibration)");
    return;
  }
  try {
    m.slam->Finish();
    const fs::path mov(m.file);
    const fs::path traj = fs::path(mov).replace_extension(".trajectory.tum");
    const fs::path cloud = fs::path(mov).replace_extension(".cloud.ply");
    const Trajectory t = m.slam->GetTrajectory();
    WriteTumTrajectory(traj, t);
    lsdslam::WritePly(cloud, m.slam->GetPointCloud());
    spdlog::info(
        "station: SLAM took {} pair(s), skipped {} (the file has them all), mapping dropped {}; {} poses -> {}, "
        "cloud -> {}; health {}",
        m.fed.load(), m.skipped.load(), m.slam->timing().slam.frames_dropped, t.size(), traj.string(), cloud.string(),
        lsdslam::ToString(m.slam->GetHealth().verdict));
    m.dropped = m.slam->timing().slam.frames_dropped;
    m.poses = static_cast<int64_t>(t.size());
    if (m.fusion) m.fusion->Finish(t, traj);
  } catch (const std::exception& e) {
    spdlog::error("station: finishing the SLAM: {}", e.what());
  }
}

}  // namespace serdp::station
