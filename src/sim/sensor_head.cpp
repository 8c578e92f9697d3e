#include "sim/sensor_head.h"

#include <spdlog/spdlog.h>

#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>

#include "core/error.h"

namespace serdp::sim {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr uint16_t kSimDeviceId = 7892;

void WaitUntil(const Clock& clock, Timestamp t) {
  for (;;) {
    const int64_t left = t - clock.Now();
    if (left <= 0) return;
    std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<int64_t>(left, 5'000'000)));
  }
}
}  // namespace

SonarExtrinsic DefaultSonarExtrinsic(double baseline) {
  SonarExtrinsic e;
  e.R = (Eigen::AngleAxisd(0.8 * kDeg, Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(0.5 * kDeg, Eigen::Vector3d::UnitY()))
            .toRotationMatrix();
  const Eigen::Vector3d sonar_in_cam(baseline / 2, 0.10, -0.03);
  e.t = -e.R * sonar_in_cam;
  return e;
}

void ApplyScenePreset(const std::string& scene_name, SensorHeadOptions* head) {
  if (scene_name != "cad") return;
  head->gantry.arm_radius = 0.3;
  head->gantry.head_height = 0.25;
  head->cameras.exposure = 0.2;
}

void SensorHeadOptions::Validate() const {
  scene.Validate();
  if (trajectory.empty()) gantry.Validate();
  cameras.Validate();
  sonar.Validate();
  SERDP_CHECK_ARG(sonar_rate >= 0 && sonar_rate <= 100, "sonar_rate must be in [0, 100] Hz, got ", sonar_rate);
  SERDP_CHECK_ARG(std::abs(extrinsic.R.determinant() - 1) < 1e-6, "sonar extrinsic R is not a rotation");
}

oculus::FireConfig FireConfigFor(const SonarOptions& s) {
  oculus::FireConfig c;
  c.range_m = s.max_range;
  c.gain_percent = s.gain_percent;
  c.gamma = static_cast<uint8_t>(std::clamp(std::lround(s.gamma * 255.0), 1L, 255L));
  c.freq = s.mode == SonarMode::kHighFrequency ? oculus::FreqMode::kHighFrequency : oculus::FreqMode::kLowFrequency;
  c.data_bits = 8;
  c.n_beams = s.beams;
  c.version = 2;
  c.speed_of_sound = s.speed_of_sound;
  return c;
}

SonarOptions SonarOptionsFor(const oculus::FireConfig& cfg, const SonarOptions& base) {
  SonarOptions s = base;
  s.mode = cfg.freq == oculus::FreqMode::kLowFrequency ? SonarMode::kLowFrequency : SonarMode::kHighFrequency;
  s.beams = cfg.n_beams == 512 ? 512 : 256;
  s.max_range = std::clamp(cfg.range_m, 0.11, s.mode == SonarMode::kHighFrequency ? 10.0 : 40.0);
  s.range_resolution = 0;
  s.gain_percent = std::clamp(cfg.gain_percent, 1.0, 100.0);
  s.gamma = (cfg.gamma == 0 || cfg.gamma == 255) ? 1.0 : cfg.gamma / 255.0;
  if (cfg.speed_of_sound > 1300 && cfg.speed_of_sound < 1700) s.speed_of_sound = cfg.speed_of_sound;
  return s;
}

oculus::Bytes ToOculusMessage(const SonarFrame& f, const oculus::FireConfig& cfg) {
  oculus::PingContent c;
  c.n_ranges = f.intensity.rows;
  c.n_beams = f.intensity.cols;
  c.bearings = f.bearings_centideg;
  const int bits = cfg.data_bits;
  const double max_value = bits >= 32 ? 4294967295.0 : static_cast<double>((uint64_t{1} << bits) - 1);
  c.samples.resize(static_cast<size_t>(c.n_ranges) * c.n_beams);
  for (int r = 0; r < c.n_ranges; ++r) {
    const float* lv = f.level.ptr<float>(r);
    const uint8_t* u8 = f.intensity.ptr<uint8_t>(r);
    for (int b = 0; b < c.n_beams; ++b) {
      // 8-bit pings carry exactly the frame's 8-bit image.
      c.samples[static_cast<size_t>(r) * c.n_beams + b] =
          bits == 8 ? u8[b] : static_cast<uint32_t>(std::min(max_value, std::floor(lv[b] * max_value + 0.5)));
    }
  }
  c.range_resolution = f.range_resolution;
  c.frequency = f.frequency;
  c.speed_of_sound_used = f.speed_of_sound;
  c.ping_id = static_cast<uint32_t>(f.ping_id);
  c.ping_start_time = f.sim_time;
  c.temperature = 20.0;
  c.pressure = 1.0;
  c.src_device_id = kSimDeviceId;
  oculus::FireConfig cc = cfg;
  cc.n_beams = c.n_beams;
  return oculus::BuildPing(cc, c);
}

struct SensorHead::State {
  SensorHeadOptions opt;
  const Clock& clock;
  Timestamp start;
  std::unique_ptr<Scene> scene;
  std::unique_ptr<Motion> motion;
  std::unique_ptr<StereoRenderer> stereo;
  std::unique_ptr<SonarRenderer> sonar;
  SonarExtrinsic extrinsic;
  Eigen::Isometry3d left_from_sonar = Eigen::Isometry3d::Identity();
  int64_t next_frame = 0;
  int64_t next_ping = 0;
  std::atomic<int64_t> ping_counter{0};
  // Renderer for client-fired configurations (PingSource); rebuilt when the config changes.
  std::mutex fired_mutex;
  std::unique_ptr<SonarRenderer> fired;
  oculus::FireConfig fired_cfg;

  State(SensorHeadOptions o, const Clock& c, std::optional<Timestamp> s) : opt(std::move(o)), clock(c) {
    opt.Validate();
    start = s ? *s : clock.Now();
    scene = std::make_unique<Scene>(opt.scene);
    if (opt.trajectory.empty()) {
      motion = std::make_unique<GantryMotion>(opt.gantry);
    } else {
      motion = std::make_unique<TrajectoryMotion>(opt.trajectory);
    }
    stereo = std::make_unique<StereoRenderer>(*scene, opt.cameras);
    sonar = std::make_unique<SonarRenderer>(*scene, opt.sonar);
    extrinsic = opt.extrinsic;
    left_from_sonar.linear() = extrinsic.R.transpose();
    left_from_sonar.translation() = -extrinsic.R.transpose() * extrinsic.t;
  }

  double MotionTime(Timestamp t) const { return static_cast<double>(t - start) * 1e-9; }
  Timestamp FrameTime(int64_t k) const {
    return start + static_cast<int64_t>(std::llround(static_cast<double>(k) * 1e9 / opt.cameras.fps));
  }
  Timestamp PingTime(int64_t k) const {
    return start + static_cast<int64_t>(std::llround(static_cast<double>(k) * 1e9 / opt.sonar_rate));
  }
  Eigen::Isometry3d WorldFromSonar(Timestamp t) const { return motion->WorldFromHead(MotionTime(t)) * left_from_sonar; }

  StereoFrame Stereo(int64_t k) const {
    const Timestamp t = FrameTime(k);
    StereoFrame f = stereo->Render(*motion, MotionTime(t), opt.seed, k, opt.parallel);
    f.t = t;
    return f;
  }

  SonarFrame Ping(const SonarRenderer& r, Timestamp t) {
    const int64_t id = ping_counter.fetch_add(1);
    SonarFrame f = r.Render(WorldFromSonar(t), opt.seed, id, opt.parallel);
    f.t = t;
    f.sim_time = MotionTime(t);
    return f;
  }

  SonarFrame PingFor(const oculus::FireConfig& cfg, Timestamp t) {
    std::lock_guard<std::mutex> lock(fired_mutex);
    if (!fired || !(fired_cfg == cfg)) {
      fired = std::make_unique<SonarRenderer>(*scene, SonarOptionsFor(cfg, opt.sonar));
      fired_cfg = cfg;
    }
    return Ping(*fired, t);
  }
};

namespace {
class HeadPingSource final : public oculus::PingSource {
 public:
  explicit HeadPingSource(std::shared_ptr<SensorHead::State> s) : state_(std::move(s)) {}
  oculus::SonarImage Render(const oculus::FireConfig& cfg, int n_beams, Timestamp t) override;

 private:
  std::shared_ptr<SensorHead::State> state_;
};
}  // namespace

SensorHead::SensorHead(SensorHeadOptions options, const Clock& clock, std::optional<Timestamp> start)
    : state_(std::make_shared<State>(std::move(options), clock, start)) {}

SensorHead::~SensorHead() = default;

StereoFrame SensorHead::NextStereoFrame() {
  const int64_t k = state_->next_frame++;
  if (state_->opt.realtime) WaitUntil(state_->clock, state_->FrameTime(k));
  return state_->Stereo(k);
}

SensorSample SensorHead::Next() {
  State& s = *state_;
  const bool pings = s.opt.sonar_rate > 0;
  if (!pings || s.FrameTime(s.next_frame) <= s.PingTime(s.next_ping)) return NextStereoFrame();
  const Timestamp t = s.PingTime(s.next_ping++);
  if (s.opt.realtime) WaitUntil(s.clock, t);
  return s.Ping(*s.sonar, t);
}

StereoFrame SensorHead::RenderStereo(int64_t index) const { return state_->Stereo(index); }

SonarFrame SensorHead::RenderPing(Timestamp t) { return state_->Ping(*state_->sonar, t); }

oculus::Bytes SensorHead::RenderPingMessage(Timestamp t, const oculus::FireConfig& cfg) {
  return ToOculusMessage(state_->PingFor(cfg, t), cfg);
}

oculus::SonarImage HeadPingSource::Render(const oculus::FireConfig& cfg, int n_beams, Timestamp t) {
  oculus::FireConfig c = cfg;
  c.n_beams = n_beams;
  return state_->PingFor(c, t).ToSonarImage();
}

std::shared_ptr<oculus::PingSource> SensorHead::MakePingSource() { return std::make_shared<HeadPingSource>(state_); }

Timestamp SensorHead::start() const { return state_->start; }
Timestamp SensorHead::FrameTime(int64_t index) const { return state_->FrameTime(index); }
Timestamp SensorHead::PingTime(int64_t index) const { return state_->PingTime(index); }
double SensorHead::MotionTime(Timestamp t) const { return state_->MotionTime(t); }
Eigen::Isometry3d SensorHead::WorldFromLeft(Timestamp t) const { return state_->motion->WorldFromHead(MotionTime(t)); }
Eigen::Isometry3d SensorHead::WorldFromSonar(Timestamp t) const { return state_->WorldFromSonar(t); }
const StereoCalibration& SensorHead::calibration() const { return state_->stereo->calibration(); }
const SonarExtrinsic& SensorHead::extrinsic() const { return state_->extrinsic; }
const SensorHeadOptions& SensorHead::options() const { return state_->opt; }
const Scene& SensorHead::scene() const { return *state_->scene; }
const Motion& SensorHead::motion() const { return *state_->motion; }

}  // namespace serdp::sim
