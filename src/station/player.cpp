// serdp_player --ui: the recording's sample times are read once (no decoding); a seek picks,
// per stream, the sample whose pts is nearest t, decodes just those (MovReader::Seek to the
// earliest, then Next until each is found) and keeps their JPEGs in a small cache the page's
// <img> requests are served from. Requests run on the server's one io thread, one at a time.
#include "station/player.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <filesystem>
#include <map>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/json.h"
#include "core/ply.h"
#include "core/trajectory.h"
#include "images.h"
#include "impl.h"
#include "oculus/fan_image.h"
#include "videoencoder/reader.h"

namespace serdp::station {

namespace fs = std::filesystem;
namespace ve = videoencoder;

namespace {

constexpr int kSonarKind = 2;         // image kinds: 0 left / cam0, 1 right, 2 sonar fan
constexpr size_t kCacheEntries = 48;  // JPEGs kept: a few seeks' worth

// Index of the value nearest t in sorted `v` (the earlier one on a tie); -1 if empty.
int64_t Nearest(const std::vector<int64_t>& v, int64_t t) {
  if (v.empty()) return -1;
  const auto it = std::lower_bound(v.begin(), v.end(), t);
  if (it == v.begin()) return 0;
  if (it == v.end()) return static_cast<int64_t>(v.size()) - 1;
  const auto i = it - v.begin();
  return (*it - t) < (t - *(it - 1)) ? i : i - 1;
}

double Round3(double v) { return std::round(v * 1000) / 1000; }

}  // namespace

void PlayerOptions::Validate() const {
  station.Validate();
  SERDP_CHECK_ARG(!file.empty(), "PlayerOptions.file is empty");
  SERDP_CHECK_ARG(image_width >= 64 && image_width <= 1920, "PlayerOptions.image_width must be in [64, 1920]");
  SERDP_CHECK_ARG(fan_width >= 64 && fan_width <= 1920, "PlayerOptions.fan_width must be in [64, 1920]");
  SERDP_CHECK_ARG(jpeg_quality >= 10 && jpeg_quality <= 100, "PlayerOptions.jpeg_quality must be in [10, 100]");
  SERDP_CHECK_ARG(max_cloud_points >= 0, "PlayerOptions.max_cloud_points must be >= 0");
}

struct Player::Impl : Server {
  PlayerOptions po;
  std::unique_ptr<ve::MovReader> reader;  // decoding reader (io thread only)
  std::vector<std::string> roles;         // per image kind 0, 1
  std::vector<std::vector<int64_t>> pts;  // per image kind (0, 1 video, 2 sonar): sample pts in ns
  int64_t duration_ns = 0;
  Trajectory traj;
  std::vector<float> cloud;  // xyz, subsampled to max_cloud_points
  int64_t cloud_file_points = 0;
  std::vector<float> voxels;  // serdp_recorder --fuse's X.occupied.ply (voxel centres), when there
  std::string voxels_file;
  std::string traj_file, cloud_file;
  oculus::FanImageRenderer fan;
  struct Decoded {
    std::shared_ptr<const std::string> jpeg;
    int64_t pts_ns = 0;  // as the decoding reader gave it (the scan's is the timeline's)
  };
  std::map<std::pair<int, int64_t>, Decoded> cache;
  std::deque<std::pair<int, int64_t>> cache_order;
  std::atomic<int64_t> seeks{0}, decoded{0};

  explicit Impl(PlayerOptions o)
      : Server(o.station), po(std::move(o)), fan([&] {
          oculus::FanImageOptions f;
          f.width = po.fan_width;
          return f;
        }()) {
    index = "/player.html";
    Scan();
    LoadSlam();
  }

  void Scan() {
    if (!fs::is_regular_file(po.file)) throw NoInputError(po.file + ": no such file");
    ve::ReaderOptions scan_opt;
    scan_opt.decode_video = false;
    ve::MovReader scan(po.file, scan_opt);
    const size_t nv = std::min<size_t>(2, scan.video_tracks().size());
    for (size_t i = 0; i < nv; ++i) roles.push_back(scan.tracks()[static_cast<size_t>(scan.video_tracks()[i])].role);
    pts.assign(3, {});
    while (auto s = scan.Next()) {
      if (auto* v = std::get_if<ve::VideoSample>(&*s)) {
        if (v->track < 2) pts[static_cast<size_t>(v->track)].push_back(v->pts.ns);
      } else {
        pts[kSonarKind].push_back(std::get<ve::SonarSample>(*s).pts.ns);
      }
    }
    for (auto& p : pts) {
      std::sort(p.begin(), p.end());
      if (!p.empty()) duration_ns = std::max(duration_ns, p.back());
    }
    SERDP_CHECK_THROW(!pts[0].empty() || !pts[kSonarKind].empty(), FormatError, po.file, ": no video or sonar samples");
    reader = std::make_unique<ve::MovReader>(po.file);
    spdlog::info("player: {}: {} + {} frames, {} pings, {:.2f} s", po.file, pts[0].size(), pts[1].size(),
                 pts[kSonarKind].size(), static_cast<double>(duration_ns) * 1e-9);
  }

  void LoadSlam() {
    fs::path t, c;
    if (!po.slam_dir.empty()) {
      t = fs::path(po.slam_dir) / "trajectory.tum";
      c = fs::path(po.slam_dir) / "cloud.ply";
      if (!fs::is_regular_file(t)) throw NoInputError(po.slam_dir + ": no trajectory.tum (an lsd_slam_cli -o folder)");
    } else {
      t = fs::path(po.file).replace_extension(".trajectory.tum");
      c = fs::path(po.file).replace_extension(".cloud.ply");
    }
    if (fs::is_regular_file(t)) {
      traj = ReadTumTrajectory(t);
      std::sort(traj.begin(), traj.end(), [](const StampedPose& a, const StampedPose& b) { return a.t < b.t; });
      traj_file = t.string();
    }
    if (fs::is_regular_file(c)) {
      const PlyVertices v = ReadPlyVertexTable(c);
      const int x = v.Column("x"), y = v.Column("y"), z = v.Column("z");
      SERDP_CHECK_THROW(x >= 0 && y >= 0 && z >= 0, FormatError, c.string(), ": no x, y, z vertex properties");
      const size_t step = po.max_cloud_points > 0
                              ? std::max<size_t>(1, (v.size() + static_cast<size_t>(po.max_cloud_points) - 1) /
                                                        static_cast<size_t>(po.max_cloud_points))
                              : 0;
      for (size_t i = 0; step > 0 && i < v.size(); i += step)
        for (int col : {x, y, z}) cloud.push_back(static_cast<float>(v.At(i, col)));
      cloud_file = c.string();
      cloud_file_points = static_cast<int64_t>(v.size());
    }
    const fs::path occ = fs::path(po.file).replace_extension(".occupied.ply");
    if (po.slam_dir.empty() && fs::is_regular_file(occ)) {
      const PlyVertices v = ReadPlyVertexTable(occ);
      const int x = v.Column("x"), y = v.Column("y"), z = v.Column("z");
      SERDP_CHECK_THROW(x >= 0 && y >= 0 && z >= 0, FormatError, occ.string(), ": no x, y, z vertex properties");
      for (size_t i = 0; i < v.size(); ++i)
        for (int col : {x, y, z}) voxels.push_back(static_cast<float>(v.At(i, col)));
      voxels_file = occ.string();
    }
    if (!traj_file.empty() || !cloud_file.empty())
      spdlog::info("player: SLAM: {} poses ({}), {} cloud points ({})", traj.size(), traj_file, cloud.size() / 3,
                   cloud_file);
  }

  // The JPEGs of (kind, index) for every target not cached yet, in one pass from the earliest.
  void Decode(std::vector<std::pair<int, int64_t>> want) {
    std::erase_if(want, [&](const auto& k) { return k.second < 0 || cache.count(k); });
    if (want.empty()) return;
    int64_t lo = INT64_MAX, hi = INT64_MIN;
    for (const auto& [kind, i] : want) {
      lo = std::min(lo, pts[static_cast<size_t>(kind)][static_cast<size_t>(i)]);
      hi = std::max(hi, pts[static_cast<size_t>(kind)][static_cast<size_t>(i)]);
    }
    reader->Seek(Timestamp{lo});
    while (!want.empty()) {
      auto s = reader->Next();
      if (!s) break;
      int kind = kSonarKind;
      int64_t idx = 0, t = 0;
      if (auto* v = std::get_if<ve::VideoSample>(&*s)) {
        kind = v->track, idx = v->index, t = v->pts.ns;
      } else {
        idx = std::get<ve::SonarSample>(*s).index, t = std::get<ve::SonarSample>(*s).pts.ns;
      }
      const auto it = std::find(want.begin(), want.end(), std::make_pair(kind, idx));
      if (it != want.end()) {
        want.erase(it);
        std::shared_ptr<const std::string> jpeg;
        if (kind == kSonarKind) {
          if (auto view = std::get<ve::SonarSample>(*s).View())
            jpeg = EncodeJpeg(-1, fan.Render(*view), po.jpeg_quality);
        } else {
          jpeg = EncodeJpeg(-1, PreviewImage(std::get<ve::VideoSample>(*s).image, po.image_width), po.jpeg_quality);
        }
        if (jpeg) Put({kind, idx}, {std::move(jpeg), t});
        ++decoded;
      }
      if (t > hi) break;  // past every target: what is left did not decode
    }
  }

  void Put(std::pair<int, int64_t> key, Decoded d) {
    cache[key] = std::move(d);
    cache_order.push_back(key);
    while (cache_order.size() > kCacheEntries) {
      cache.erase(cache_order.front());
      cache_order.pop_front();
    }
  }

  Reply Json(const std::string& body) { return Reply{200, "application/json", body}; }
  Reply Fail(int status, const std::string& why) {
    JsonWriter j;
    j.BeginObject().Member("ok", false).Member("error", why).EndObject();
    return Reply{status, "application/json", j.str()};
  }

  static double Param(const Query& q, const char* key) {
    const auto it = q.find(key);
    SERDP_CHECK_ARG(it != q.end() && !it->second.empty(), "missing '", key, "'");
    char* end = nullptr;
    const double v = std::strtod(it->second.c_str(), &end);
    SERDP_CHECK_ARG(end && *end == 0 && std::isfinite(v), "'", key, "' must be a number, got '", it->second, "'");
    return v;
  }

  Reply Info() {
    JsonWriter j(9);
    j.BeginObject().Member("type", "info").Member("file", fs::path(po.file).filename().string());
    j.Member("duration_s", static_cast<double>(duration_ns) * 1e-9).Key("streams").BeginArray();
    for (size_t k = 0; k < pts.size(); ++k) {
      if (pts[k].empty()) continue;
      j.BeginObject().Member("kind", static_cast<int>(k)).Member("role", k < roles.size() ? roles[k] : "sonar");
      j.Member("count", static_cast<int64_t>(pts[k].size()));
      j.Member("first_s", static_cast<double>(pts[k].front()) * 1e-9)
          .Member("last_s", static_cast<double>(pts[k].back()) * 1e-9)
          .EndObject();
    }
    j.EndArray().Key("slam").BeginObject().Member("trajectory_file", traj_file).Member("cloud_file", cloud_file);
    j.Member("poses", static_cast<int64_t>(traj.size())).Key("t").BeginArray();
    for (const auto& p : traj) j.Value(p.t);
    j.EndArray().Key("trajectory").BeginArray();
    for (const auto& p : traj) j.Value(Round3(p.p.x())).Value(Round3(p.p.y())).Value(Round3(p.p.z()));
    j.EndArray()
        .Member("cloud_points", cloud_file_points)
        .Member("cloud_shown", static_cast<int64_t>(cloud.size() / 3));
    j.Key("cloud").BeginArray();
    for (float v : cloud) j.Value(Round3(v));
    j.EndArray().Member("voxels_file", voxels_file).Member("voxels_count", static_cast<int64_t>(voxels.size() / 3));
    j.Key("voxels").BeginArray();
    for (float v : voxels) j.Value(Round3(v));
    j.EndArray().EndObject().EndObject();
    return Json(j.str());
  }

  // What the page shows at t: per stream the nearest sample (decoded now, served by /api/image).
  Reply Seek(const Query& q) {
    const double t_s = Param(q, "t");
    SERDP_CHECK_ARG(t_s >= 0, "'t' must be >= 0");
    const int64_t t = static_cast<int64_t>(std::llround(t_s * 1e9));
    ++seeks;
    std::vector<std::pair<int, int64_t>> at;
    for (int k = 0; k < 3; ++k) at.emplace_back(k, Nearest(pts[static_cast<size_t>(k)], t));
    Decode(at);
    JsonWriter j(15);
    j.BeginObject().Member("type", "seek").Member("t", t_s).Key("samples").BeginArray();
    for (const auto& [k, i] : at) {
      if (i < 0) continue;
      const int64_t p = pts[static_cast<size_t>(k)][static_cast<size_t>(i)];
      j.BeginObject()
          .Member("kind", k)
          .Member("index", i)
          .Member("pts_ns", p)
          .Member("pts_s", static_cast<double>(p) * 1e-9);
      const auto it = cache.find({k, i});
      j.Member("image",
               it != cache.end() ? "/api/image?kind=" + std::to_string(k) + "&index=" + std::to_string(i) : "");
      if (it != cache.end()) j.Member("decoded_pts_ns", it->second.pts_ns);
      j.EndObject();
    }
    j.EndArray();
    // The left frame after the one shown ("every frame" playback steps through them), the one before.
    const int lead = pts[0].empty() ? kSonarKind : 0;
    const auto& lp = pts[static_cast<size_t>(lead)];
    const int64_t shown = at[static_cast<size_t>(lead)].second;
    if (shown >= 0 && shown + 1 < static_cast<int64_t>(lp.size()))
      j.Member("next_s", static_cast<double>(lp[static_cast<size_t>(shown + 1)]) * 1e-9);
    if (shown > 0) j.Member("previous_s", static_cast<double>(lp[static_cast<size_t>(shown - 1)]) * 1e-9);
    if (!traj.empty()) {
      const auto it =
          std::lower_bound(traj.begin(), traj.end(), t_s, [](const StampedPose& a, double v) { return a.t < v; });
      size_t i = static_cast<size_t>(it - traj.begin());
      if (i == traj.size() || (i > 0 && t_s - traj[i - 1].t <= traj[i].t - t_s)) --i;
      const auto& p = traj[i];
      j.Key("pose").BeginObject().Member("index", static_cast<int64_t>(i)).Member("t", p.t);
      j.Key("position").BeginArray().Value(p.p.x()).Value(p.p.y()).Value(p.p.z()).EndArray();
      j.Key("q").BeginArray().Value(p.q.w()).Value(p.q.x()).Value(p.q.y()).Value(p.q.z()).EndArray().EndObject();
    }
    j.EndObject();
    return Json(j.str());
  }

  Reply Image(const Query& q) {
    const double k = Param(q, "kind"), i = Param(q, "index");
    SERDP_CHECK_ARG(k == 0 || k == 1 || k == 2, "'kind' must be 0, 1 or 2");
    const auto& p = pts[static_cast<size_t>(k)];
    SERDP_CHECK_ARG(i >= 0 && i < static_cast<double>(p.size()) && i == std::floor(i), "no sample ", i, " of kind ", k);
    const std::pair<int, int64_t> key{static_cast<int>(k), static_cast<int64_t>(i)};
    Decode({key});
    const auto it = cache.find(key);
    if (it == cache.end()) return Fail(404, "sample did not decode");
    return Reply{200, "image/jpeg", *it->second.jpeg};
  }

  Reply Route(std::string_view method, std::string_view path, const Query& q) override {
    if (method != "GET") return Reply{405, "text/plain", "use GET\n"};
    try {
      if (path == "/api/info") return Info();
      if (path == "/api/seek") return Seek(q);
      if (path == "/api/image") return Image(q);
      if (path == "/api/status") {
        JsonWriter j;
        j.BeginObject().Member("type", "status").Member("seeks", seeks.load()).Member("decoded", decoded.load());
        j.Key("station").BeginObject().Member("refused", refused.load()).Member("http_requests", http_requests.load());
        j.EndObject().EndObject();
        return Json(j.str());
      }
    } catch (const InvalidArgument& e) {
      return Fail(400, e.what());
    } catch (const std::exception& e) {  // a file that stops decoding mid-way: said, the player goes on
      spdlog::warn("player: {} {}", std::string(path), e.what());
      return Fail(500, e.what());
    }
    return Reply{404, "text/plain", "not found\n"};
  }
};

Player::Player(PlayerOptions options) {
  options.Validate();
  impl_ = std::make_shared<Impl>(std::move(options));
}

Player::~Player() { Stop(); }

void Player::Start() {
  if (impl_->started) return;
  impl_->Listen();
  spdlog::info("player: {}", url());
}

void Player::Stop() {
  Impl& m = *impl_;
  if (!m.started || m.stopped) return;
  m.stopped = true;
  m.Wake();
  m.Close();
}

uint16_t Player::port() const { return impl_->bound_port; }
std::string Player::url() const { return impl_->Url(); }
StationStats Player::stats() const { return impl_->Stats(); }

}  // namespace serdp::station
