// serdp_recorder --fuse: the sonar's pings fused into an occupancy grid (fusion::
// AcousticIntegrator, sonar only) with the live SLAM's poses, on a thread at nice 10. A ping
// waits until the SLAM has a pose after it (the pose is interpolated at the ping's receive
// time), so nothing is fused on a guess; pings the thread never saw, or that waited too long,
// are counted. The working volume is the box of the first pings' strongest returns, grown by a
// margin (the offline pipeline does the same over every ping). The live grid is for the page:
// on two cores the thread keeps up with only some of the pings, so the outputs at the end come
// from the finalized file, every ping and stereo frame fused with the final trajectory.
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <mutex>
#include <thread>

#include "core/json.h"
#include "core/output.h"
#include "core/sonar_geometry.h"
#include "fusion/oculus_adapter.h"
#include "fusion/pipeline.h"
#include "fusion/sonar_fusion.h"
#include "fusion/surface.h"
#include "fusion/voxel_grid.h"
#include "impl.h"
#include "recorder/recorder.h"

namespace serdp::station {

namespace fs = std::filesystem;
using SteadyTime = std::chrono::steady_clock;

namespace {
constexpr size_t kMaxWaiting = 256;  // pings waiting for a pose before the oldest is dropped
constexpr size_t kBoundPings = 8;    // pings whose returns set the working volume
constexpr double kBoundsMargin = 0.5;
constexpr double kMaxSide = 6.0;          // m: the working volume's side at most
constexpr double kMaxPoseGap = 0.25;      // s: a ping this far from every pose has none
constexpr size_t kMaxPagePoints = 20000;  // occupied voxels sent to a page

Eigen::Isometry3d LeftFromSonar(const SonarExtrinsic& e) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = e.R.transpose();
  T.translation() = -e.R.transpose() * e.t;
  return T;
}
}  // namespace

struct LiveFusion::Impl {
  Station::Impl& st;
  fs::path mov, extrinsic_file;
  int64_t start_ns = 0;
  Eigen::Isometry3d left_from_sonar;
  fusion::VoxelGrid grid;
  fusion::AcousticOptions ao;
  std::optional<fusion::AcousticIntegrator> integrator;  // once the working volume is known
  Eigen::AlignedBox3d bounds;

  std::mutex mutex;
  std::condition_variable cv;
  bool stop = false, finished = false;
  Trajectory traj;  // the SLAM's newest (guarded)
  std::thread thread;

  struct Ping {
    double t = 0;  // s from the recording's start
    oculus::SharedBytes bytes;
  };
  std::deque<Ping> waiting;
  std::vector<std::pair<oculus::SonarImage, Eigen::Isometry3d>> early;  // before the volume is known
  std::vector<double> xs[3];
  int64_t last_seq = -1;
  int64_t taken = 0, skipped = 0, dropped = 0, without_pose = 0, unparsable = 0, fused = 0;
  double integrate_s = 0;  // time in AcousticIntegrator::Integrate (what limits the pings taken)

  Impl(Station::Impl& s, fs::path m, int64_t start, const fs::path& extrinsic, double voxel)
      : st(s),
        mov(std::move(m)),
        extrinsic_file(extrinsic),
        start_ns(start),
        left_from_sonar(LeftFromSonar(ReadSonarExtrinsic(extrinsic))),
        grid([voxel] {
          fusion::VoxelGridOptions g;
          g.voxel_size = voxel;
          return g;
        }()) {
    ao.shadow_from_vision = false;  // sonar only
    ao.parallel = false;            // one low-priority thread: capture first
  }

  bool Wait(std::chrono::milliseconds d) {
    std::unique_lock l(mutex);
    cv.wait_for(l, d, [this] { return stop; });
    return !stop;
  }

  void Poll() {
    Timestamp t;
    int64_t seq = 0;
    oculus::SharedBytes b = st.rec.LatestPing(&t, &seq);
    if (!b || seq == last_seq) return;
    if (last_seq >= 0 && seq > last_seq + 1) skipped += seq - last_seq - 1;
    last_seq = seq;
    const double tr = static_cast<double>(t.ns - start_ns) * 1e-9;
    if (tr < 0) return;  // before the recording (and the SLAM) started
    ++taken;
    waiting.push_back({tr, std::move(b)});
    if (waiting.size() > kMaxWaiting) {
      waiting.pop_front();
      ++dropped;
    }
  }

  // The working volume from the strongest return of every 4th beam of the first pings.
  void AddBoundPoints(const oculus::SonarImage& img, const Eigen::Isometry3d& ws) {
    const fusion::BeamDetections det = fusion::DetectReturns(img, ao);
    for (const auto& ret : fusion::StrongestReturns(img, det, ao, 4)) {
      const Eigen::Vector3d p = ws * SonarPolarToCartesian({ret.range, img.bearings[ret.beam], 0});
      for (int k = 0; k < 3; ++k) xs[k].push_back(p[k]);
    }
  }

  bool MakeVolume() {
    if (xs[0].size() < 10) return false;
    for (int k = 0; k < 3; ++k) {
      auto& v = xs[k];
      std::sort(v.begin(), v.end());
      double lo = v[v.size() * 2 / 100] - kBoundsMargin, hi = v[v.size() * 98 / 100] + kBoundsMargin;
      if (hi - lo > kMaxSide) lo = (lo + hi - kMaxSide) / 2, hi = lo + kMaxSide;
      bounds.min()[k] = lo;
      bounds.max()[k] = hi;
    }
    integrator.emplace(grid, ao, bounds);
    spdlog::info("station: fusion volume [{:.2f} {:.2f} {:.2f}] .. [{:.2f} {:.2f} {:.2f}] m, voxel {} m",
                 bounds.min().x(), bounds.min().y(), bounds.min().z(), bounds.max().x(), bounds.max().y(),
                 bounds.max().z(), grid.options().voxel_size);
    for (const auto& [img, ws] : early) Integrate(img, ws);
    early.clear();
    return true;
  }

  void Integrate(const oculus::SonarImage& img, const Eigen::Isometry3d& ws) {
    const auto t0 = SteadyTime::now();
    integrator->Integrate(img, ws);
    integrate_s += std::chrono::duration<double>(SteadyTime::now() - t0).count();
    ++fused;
  }

  // Fuses the waiting pings that have a pose; `last`: every one (the run ended).
  void Fuse(const Trajectory& tr, bool last) {
    while (!waiting.empty()) {
      if (!last && (tr.empty() || waiting.front().t > tr.back().t)) return;  // its pose is not there yet
      const Ping p = std::move(waiting.front());
      waiting.pop_front();
      const auto pose = tr.empty() ? std::nullopt : InterpolatePose(tr, p.t, kMaxPoseGap);
      if (!pose) {
        ++without_pose;
        continue;
      }
      const auto view = oculus::PingView::TryParse(p.bytes);
      if (!view) {
        ++unparsable;
        continue;
      }
      const oculus::SonarImage img = fusion::ToPolarImage(*view);
      const Eigen::Isometry3d ws = *pose * left_from_sonar;
      if (integrator) {
        Integrate(img, ws);
        continue;
      }
      AddBoundPoints(img, ws);
      early.emplace_back(img, ws);
      if (early.size() >= kBoundPings && !MakeVolume() && early.size() > 8 * kBoundPings) {
        early.erase(early.begin());  // pings with (almost) no returns: keep waiting for some, bounded
        ++dropped;
      }
    }
    if (last && !integrator && !MakeVolume()) {
      without_pose += static_cast<int64_t>(early.size());
      early.clear();
    }
  }

  void Counters(JsonWriter& j) {
    j.Member("pings_taken", taken).Member("pings_skipped", skipped).Member("pings_dropped_waiting", dropped);
    j.Member("pings_without_pose", without_pose).Member("pings_unparsable", unparsable).Member("pings_fused", fused);
    j.Member("voxel_m", grid.options().voxel_size)
        .Member("integrate_ms_per_ping", fused > 0 ? integrate_s * 1e3 / static_cast<double>(fused) : 0.0);
  }

  void Publish() {
    const std::vector<fusion::VoxelKey> occ = grid.OccupiedVoxels();
    JsonWriter j(6);
    j.BeginObject().Member("type", "fusion");
    Counters(j);
    j.Member("occupied", static_cast<int64_t>(occ.size())).Key("voxels").BeginArray();
    const size_t step = (occ.size() + kMaxPagePoints - 1) / kMaxPagePoints;
    for (size_t i = 0; i < occ.size(); i += std::max<size_t>(1, step)) {
      const Eigen::Vector3d c = grid.CenterOf(occ[i]);
      for (int k = 0; k < 3; ++k) j.Value(std::round(c[k] * 1000) / 1000);
    }
    j.EndArray().EndObject();
    st.Broadcast({std::make_shared<const std::string>(j.str()), false});
  }

  void Loop() {
    ::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);  // capture first
    auto next_publish = SteadyTime::now() + std::chrono::seconds(2);
    try {
      while (Wait(std::chrono::milliseconds(5))) {
        Poll();
        Trajectory tr;
        {
          std::lock_guard l(mutex);
          tr = traj;
        }
        Fuse(tr, false);
        const auto now = SteadyTime::now();
        if (now >= next_publish && st.clients.load() > 0 && integrator) {
          Publish();
          next_publish = now + std::chrono::seconds(2);
        }
      }
    } catch (const std::exception& e) {  // fusion failing never stops the recording
      spdlog::error("station: fusion stopped: {}", e.what());
    }
  }
};

LiveFusion::LiveFusion(Station::Impl& station, const fs::path& mov, int64_t record_start_ns, const fs::path& extrinsic,
                       double voxel)
    : impl_(std::make_unique<Impl>(station, mov, record_start_ns, extrinsic, voxel)) {
  spdlog::info("station: fusing the pings with the SLAM's poses (extrinsic {})", extrinsic.string());
  impl_->thread = std::thread([this] { impl_->Loop(); });
}

LiveFusion::~LiveFusion() { Finish({}, {}); }

void LiveFusion::SetTrajectory(Trajectory t) {
  std::lock_guard l(impl_->mutex);
  impl_->traj = std::move(t);
}

namespace {
void BoundsMember(JsonWriter& j, const Eigen::AlignedBox3d& b, bool known) {
  j.Key("bounds").BeginArray();
  for (int k = 0; k < 3; ++k) j.Value(known ? b.min()[k] : 0.0);
  for (int k = 0; k < 3; ++k) j.Value(known ? b.max()[k] : 0.0);
  j.EndArray();
}
}  // namespace

void LiveFusion::Finish(const Trajectory& final_trajectory, const fs::path& trajectory_file) {
  Impl& m = *impl_;
  {
    std::lock_guard l(m.mutex);
    if (m.finished) return;
    m.finished = m.stop = true;
  }
  m.cv.notify_all();
  m.thread.join();
  try {
    m.Poll();
    m.Fuse(final_trajectory, true);
    const size_t live_occupied = m.grid.OccupiedVoxels().size();
    // The final pass: what `serdp_fuse X.mov --poses X.trajectory.tum --extrinsic E` gives.
    std::optional<fusion::PipelineResult> full;
    std::string final_error;
    if (m.st.opt.fuse_final_pass && !trajectory_file.empty()) {
      spdlog::info("station: fusing every ping and stereo frame of {} with the final trajectory", m.mov.string());
      try {
        fusion::PipelineOptions po;
        po.poses = trajectory_file;
        po.extrinsic = m.extrinsic_file;
        if (!m.st.opt.slam_calib.empty()) po.calibration = fs::path(m.st.opt.slam_calib);
        po.grid.voxel_size = m.st.opt.fuse_final_voxel_m;
        full.emplace(fusion::RunPipeline(m.mov, po));
      } catch (const std::exception& e) {  // e.g. the file was not finalized: the live grid is what there is
        final_error = e.what();
        spdlog::error("station: the final fusion pass failed ({}): writing the live grid", final_error);
      }
    }
    const fusion::VoxelGrid& grid = full ? full->grid : m.grid;
    const fs::path occ = fs::path(m.mov).replace_extension(".occupied.ply");
    const fs::path mesh = fs::path(m.mov).replace_extension(".mesh.ply");
    const fs::path stats = fs::path(m.mov).replace_extension(".fusion.json");
    const auto by_source = grid.OccupiedBySource();  // serdp_fuse's voxels_occupied
    const int64_t n = by_source[1] + by_source[2] + by_source[3];
    fusion::WriteOccupiedPly(occ, grid);
    fusion::WriteMeshPly(mesh, fusion::ExtractSurface(grid));
    JsonWriter j(9);
    j.BeginObject().Member("source", full ? "file" : "live");
    if (!final_error.empty()) j.Member("final_pass_error", final_error);
    if (full) {
      const fusion::PipelineStats& s = full->stats;
      j.Member("pings", s.pings).Member("pings_fused", s.pings_fused);
      j.Member("pings_without_pose", s.pings_without_pose).Member("pings_unparsable", s.pings_unparsable);
      j.Member("frames", s.frames).Member("depth_maps_fused", s.depth_maps_fused);
      j.Member("voxel_m", grid.options().voxel_size).Member("bounds_source", s.bounds_source);
      BoundsMember(j, s.bounds, !s.bounds.isEmpty());
      j.Member("seconds", s.seconds_sonar + s.seconds_vision);
    } else {
      m.Counters(j);
      BoundsMember(j, m.bounds, m.integrator.has_value());
    }
    j.Member("occupied_voxels", static_cast<int64_t>(n))
        .Member("memory_bytes", static_cast<int64_t>(grid.MemoryBytes()));
    j.Key("voxels_occupied").BeginObject().Member("sonar", by_source[1]).Member("vision", by_source[2]);
    j.Member("both", by_source[3]).EndObject();
    j.Key("live").BeginObject();
    m.Counters(j);
    j.Member("occupied_voxels", static_cast<int64_t>(live_occupied));
    BoundsMember(j, m.bounds, m.integrator.has_value());
    j.EndObject().EndObject();
    WriteTextFile(stats, j.str() + "\n");
    spdlog::info(
        "station: live fusion took {} ping(s) ({} never seen, {} dropped waiting, {} without a pose), fused {}",
        m.taken, m.skipped, m.dropped, m.without_pose, m.fused);
    if (full)
      spdlog::info("station: final fusion: {} of {} pings and {} depth maps from the file; {} occupied voxels",
                   full->stats.pings_fused, full->stats.pings, full->stats.depth_maps_fused, n);
    spdlog::info("station: fusion -> {}, {}, {}", occ.string(), mesh.string(), stats.string());
  } catch (const std::exception& e) {
    spdlog::error("station: finishing the fusion: {}", e.what());
  }
}

}  // namespace serdp::station
