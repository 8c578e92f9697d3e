#include "lsdslam/stereo/stereo_slam.h"

#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <sstream>

#include "core/error.h"
#include "core/json.h"
#include "core/stats.h"
#include "core/yaml.h"
#include "lsdslam/stereo/illumination.h"

namespace serdp::lsdslam::stereo {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

cv::Mat Grey(const cv::Mat& img) {
  if (img.channels() == 1) return img;
  cv::Mat g;
  cv::cvtColor(img, g, img.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}

using detail::NormalisedImages;
using detail::SlamImages;

}  // namespace

Options StereoSlamOptions::DefaultStereoSlamOptions() {
  Options o;
  o.rescale_mean_idepth = false;
  o.pose_graph_scale_fixed = true;
  // Measured on the simulated orbit (docs/stereo.md): tracking down to full resolution (at
  // 320 px; wider images stop at tracking_max_width_px) and keyframes twice as often as
  // upstream keep the fast part of the gantry arc trackable.
  o.tracking_finest_level = 0;
  o.kf_dist_weight = 8.f;
  // Issue 16 item 3 (docs/lsdslam.md, cad scene): neither side of a depth edge is tracked; with
  // tracking_blur_px 1 this cut the cad scene 28.6 -> 7.1 mm, every other bound kept.
  o.tracking_occluded_margin = 0.02f;
  o.tracking_occluded_both_sides = true;
  // The tracking blur (tracking_blur_px, per 320 px of width) also feeds the maps: an edge's
  // gradient per pixel falls as 320 / width, and so do the map's gradient thresholds. At 320 px
  // nothing changes; without it the cad scene lost tracking at 960x720 and 1280x960 (too few
  // depth pixels for min_good_per_all, docs/lsdslam.md, "Sixth pass on cad").
  o.gradient_reference_width = 320;
  return o;
}

MatcherOptions StereoSlamOptions::AutoRangeMatcher() {
  MatcherOptions m;
  m.max_disparity = 0;
  return m;
}

void StereoSlamOptions::Validate() const {
  slam.Validate();
  rectifier.Validate();
  MatcherOptions m = matcher;
  if (m.max_disparity == 0) m.max_disparity = m.min_disparity + 3;  // resolved from min_depth_m later
  m.Validate();
  SERDP_CHECK_ARG(dense_min_gradient >= 0 && std::isfinite(dense_min_gradient),
                  "StereoSlamOptions.dense_min_gradient must be >= 0");
  SgmOptions g = sgm;
  g.max_disparity = m.max_disparity;
  g.Validate();
  SERDP_CHECK_ARG(std::isfinite(min_depth_m) && min_depth_m > 0, "StereoSlamOptions.min_depth_m must be > 0, got ",
                  min_depth_m);
  SERDP_CHECK_ARG(sigma_d_px > 0 && std::isfinite(sigma_d_px), "StereoSlamOptions.sigma_d_px must be > 0");
  SERDP_CHECK_ARG(tracking_max_width_px >= 0 && realtime_tracking_max_width_px >= 0,
                  "StereoSlamOptions.tracking_max_width_px and realtime_tracking_max_width_px must be >= 0");
  SERDP_CHECK_ARG(min_confidence > 0 && min_confidence <= 1, "StereoSlamOptions.min_confidence must be in (0, 1]");
  SERDP_CHECK_ARG(stereo_every_n_frames >= 0, "StereoSlamOptions.stereo_every_n_frames must be >= 0");
  SERDP_CHECK_ARG(illumination_sigma_px >= 0 && std::isfinite(illumination_sigma_px),
                  "StereoSlamOptions.illumination_sigma_px must be >= 0");
  for (const int k : {illumination_mean_downsample, realtime_illumination_mean_downsample})
    SERDP_CHECK_ARG(k == 1 || k == 2 || k == 4,
                    "StereoSlamOptions.(realtime_)illumination_mean_downsample must be 1, 2 or 4, got ", k);
  SERDP_CHECK_ARG(tracking_blur_px >= 0 && std::isfinite(tracking_blur_px),
                  "StereoSlamOptions.tracking_blur_px must be >= 0");
  SERDP_CHECK_ARG(mono_init_max_frames >= 2, "StereoSlamOptions.mono_init_max_frames must be >= 2");
  two_view.Validate();
  SERDP_CHECK_ARG(mono_bootstrap_baseline >= 0 && std::isfinite(mono_bootstrap_baseline),
                  "StereoSlamOptions.mono_bootstrap_baseline must be >= 0");
  SERDP_CHECK_ARG(mono_bootstrap_keyframe >= -1, "StereoSlamOptions.mono_bootstrap_keyframe must be >= -1");
}

void StereoSlamOptions::Describe(YamlWriter& y) const {
  y.Comment("slam: the lsdslam options, in options.yaml (lsdslam::SaveOptions)");
  y.Section("rectifier", rectifier);
  y.Section("matcher", matcher);
  y.Field("dense_matcher", dense_matcher);
  y.Field("dense_min_gradient", dense_min_gradient);
  y.Section("sgm", sgm);
  y.Field("min_depth_m", min_depth_m);
  y.Field("sigma_d_px", sigma_d_px);
  y.Field("min_confidence", min_confidence);
  y.Field("stereo_every_n_frames", stereo_every_n_frames);
  y.Field("illumination_sigma_px", illumination_sigma_px);
  y.Field("illumination_mean_downsample", illumination_mean_downsample);
  y.Field("realtime_illumination_mean_downsample", realtime_illumination_mean_downsample);
  y.Field("tracking_blur_px", tracking_blur_px);
  y.Field("tracking_blur_maps", tracking_blur_maps);
  y.Field("tracking_right_view", tracking_right_view);
  y.Field("tracking_max_width_px", tracking_max_width_px);
  y.Field("realtime_tracking_max_width_px", realtime_tracking_max_width_px);
  y.Field("mono", mono);
  y.Field("mono_stereo_init", mono_stereo_init);
  y.Field("mono_init", mono_init == MonoInit::kTwoView     ? "two_view"
                       : mono_init == MonoInit::kBootstrap ? "bootstrap"
                                                           : "random");
  y.Field("mono_init_max_frames", mono_init_max_frames);
  y.Field("mono_bootstrap_baseline", mono_bootstrap_baseline);
  y.Field("mono_bootstrap_keyframe", mono_bootstrap_keyframe);
  y.Field("two_view_max_corners", two_view.max_corners);
  y.Field("two_view_min_parallax_deg", two_view.min_parallax_deg);
  y.Field("two_view_min_inlier_share", two_view.min_inlier_share);
  y.Field("two_view_min_inliers", two_view.min_inliers);
  y.Field("two_view_ransac_px", two_view.ransac_px);
  y.Field("two_view_rectify_alpha", two_view.rectify_alpha);
  y.Field("two_view_min_density", two_view.min_density);
}

// Adds the static-stereo measurement to keyframes whose frame did not carry one (mode
// stereo_every_n_frames = 0 or a frame between two measured ones), on the mapping thread.
class KeyframeStereoExtension final : public MappingExtension {
 public:
  explicit KeyframeStereoExtension(const StereoSlam* owner) : owner_(owner) {}
  void OnNewKeyframe(DepthMap& map, const Frame& frame) override {
    if (frame.measurements || frame.right_image.empty()) return;
    const ImageF& im = frame.image(0);
    cv::Mat left(im.height, im.width, CV_32F, const_cast<float*>(im.data.data())), left8;
    left.convertTo(left8, CV_8U);
    cv::Mat right8 = frame.right_image;
    if (right8.depth() != CV_8U) frame.right_image.convertTo(right8, CV_8U);
    const DepthMeasurementImage m = owner_->Measure(left8, right8);
    map.FuseMeasurementImage(m, frame.camera(), SE3());
    map.Regularize(false);
  }

 private:
  const StereoSlam* owner_;
};

struct StereoSlam::Impl {
  StereoSlamOptions opt;
  StereoRectifier rectifier;
  StereoDepthModel model;
  PinholeCamera camera;
  Eigen::Matrix3d R_rect;  // rect_left_from_cam_left
  std::unique_ptr<KeyframeStereoExtension> extension;
  std::unique_ptr<SlamSystem> system;
  Observer* observer = nullptr;
  // Mono initialisation (StereoSlamOptions::mono_init): until `system` starts, the frames
  // are buffered and `boot` stands in (the bootstrap pass, or an idle system for the getters).
  std::unique_ptr<SlamSystem> boot;
  std::unique_ptr<TwoViewInitializer> two_view;
  std::vector<FrameInput> boot_frames;
  int init_frames = 0, init_pair_frame = -1;
  double init_ms = 0;
  SlamSystem& Sys() const { return system ? *system : *boot; }
  void BootTrack(const FrameInput& in, const cv::Mat& grey8);
  void Start(std::shared_ptr<const DepthMeasurementImage> seed);
  std::shared_ptr<const DepthMeasurementImage> BootstrapSeed();
  void WarnNoPair() const {
    spdlog::warn("stereo_slam: mono two-view initialisation found no pair in {} frames (last: {}); random depth",
                 boot_frames.size(), two_view->Describe());
  }
  int frames = 0;
  bool realtime = false;  // threaded, not blocking until mapped
  mutable std::mutex timing_mutex;
  double rectify_ms = 0, stereo_ms = 0, normalise_ms = 0;
  int stereo_frames = 0;
  DisparityStats disparity;       // guarded by timing_mutex (Measure runs on both threads)
  std::vector<float> latency_ms;  // per processed frame, guarded by timing_mutex

  static RectifierOptions RectOptions(const StereoCalibration& c, RectifierOptions r) {
    if (r.width == 0) r.width = c.left.width / 16 * 16;
    if (r.height == 0) r.height = c.left.height / 16 * 16;
    return r;
  }

  Impl(const StereoCalibration& c, const StereoSlamOptions& o) : opt(o), rectifier(c, RectOptions(c, o.rectifier)) {
    const RectifiedGeometry& g = rectifier.Geometry();
    camera = PinholeCamera{g.width, g.height, g.f, g.f, g.cx, g.cy};
    camera.Validate(kPyramidLevels);
    R_rect = g.R_left;
    model.focal_px = g.f;
    model.baseline_m = g.baseline;
    model.doffs_px = 0;  // CALIB_ZERO_DISPARITY
    model.sigma_d_px = opt.sigma_d_px;
    model.min_confidence = opt.min_confidence;
    model.Validate();
    ResolveDisparityRange(g);
    // Stereo and mono alike: the finest tracked level is narrower than 2 x tracking_max_width_px
    // (640 px -> level 1, 320 px -> level 0), raised from slam.tracking_finest_level, never lowered.
    realtime = opt.slam.threaded && !opt.slam.block_until_mapped;
    const int max_w = opt.tracking_max_width_px > 0 ? opt.tracking_max_width_px
                      : realtime                    ? opt.realtime_tracking_max_width_px
                                                    : 0;
    if (max_w > 0) {
      int l = opt.slam.tracking_finest_level;
      while (l < opt.slam.tracking_coarsest_level && (g.width >> l) >= 2 * max_w) ++l;
      opt.slam.tracking_finest_level = l;
    }
    if (opt.mono) {
      opt.slam.rescale_mean_idepth = true;
      opt.slam.pose_graph_scale_fixed = false;
      opt.slam.tracking_right_baseline = 0;
    } else {
      opt.slam.rescale_mean_idepth = false;
      opt.slam.pose_graph_scale_fixed = true;
      opt.slam.tracking_right_baseline = opt.tracking_right_view ? static_cast<float>(g.baseline) : 0.f;
    }
  }

  void ResolveDisparityRange(const RectifiedGeometry& g) {
    int d = opt.matcher.max_disparity;
    if (d == 0) {
      d = std::max(MaxDisparityForDepth(g.f, g.baseline, opt.min_depth_m, g.width, &disparity.clamped),
                   opt.matcher.min_disparity + 3);
      opt.matcher.max_disparity = d;
    }
    disparity.max_disparity = d;
    disparity.min_depth_m = g.f * g.baseline / std::max(1, d - 2);
  }

  // rect world -> camera world (world = first original left camera).
  Eigen::Isometry3d ToCam(const Eigen::Isometry3d& world_from_rect) const {
    Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
    r.linear() = R_rect;
    return r.inverse() * world_from_rect * r;
  }
};

StereoSlam::StereoSlam(const StereoCalibration& calibration, const StereoSlamOptions& options, Observer* observer) {
  options.Validate();
  calibration.Validate();
  impl_ = std::make_unique<Impl>(calibration, options);
  impl_->observer = observer;
  const Options& so = impl_->opt.slam;
  const bool offline = !so.threaded || so.block_until_mapped;
  const auto mi = options.mono_init;
  if (options.mono && !options.mono_stereo_init && mi != StereoSlamOptions::MonoInit::kRandom && offline) {
    impl_->boot = std::make_unique<SlamSystem>(impl_->camera, so);
    if (mi == StereoSlamOptions::MonoInit::kTwoView) {
      TwoViewInitOptions tv = options.two_view;
      tv.sigma_d_px = options.sigma_d_px;
      impl_->two_view = std::make_unique<TwoViewInitializer>(impl_->camera, tv);
    }
  } else {
    impl_->system = std::make_unique<SlamSystem>(impl_->camera, so, observer);
  }
  if (!impl_->opt.mono) {
    impl_->extension = std::make_unique<KeyframeStereoExtension>(this);
    impl_->Sys().AddMappingExtension(impl_->extension.get());
  }
  const auto& g = impl_->rectifier.Geometry();
  spdlog::info("stereo_slam: {} {}x{}, f {:.3f} px, baseline {:.6f} m, sigma_rho {:.5f} 1/m",
               options.mono ? "mono" : "stereo", g.width, g.height, g.f, g.baseline,
               impl_->model.SigmaInverseDepth(1.f));
  const DisparityStats& d = impl_->disparity;
  if (!options.mono) {
    spdlog::info("stereo_slam: disparity search 0..{} px: depths from {:.3f} m", d.max_disparity, d.min_depth_m);
    if (d.clamped)
      spdlog::warn(
          "stereo_slam: a {} px wide image cannot reach min_depth {:.3f} m (f B = {:.1f} px m); "
          "the search stops at {} px = {:.3f} m",
          g.width, options.min_depth_m, g.f * g.baseline, d.max_disparity, d.min_depth_m);
  }
}

StereoSlam::~StereoSlam() {
  try {
    if (impl_ && impl_->system) impl_->system->Finish();
    if (impl_ && impl_->boot) impl_->boot->Finish();
  } catch (const std::exception& e) {
    spdlog::error("stereo_slam: finishing failed: {}", e.what());
  }
}

DepthMeasurementImage StereoSlam::Measure(const cv::Mat& left_rect, const cv::Mat& right_rect) const {
  SgmOptions sgm = impl_->opt.sgm;
  sgm.max_disparity = impl_->opt.matcher.max_disparity;
  sgm.sigma_d_px = static_cast<float>(impl_->opt.sigma_d_px);
  const DisparityMap d = impl_->opt.dense_matcher ? ComputeSgmDisparity(left_rect, right_rect, sgm)
                                                  : ComputeSerdpDisparity(left_rect, right_rect, impl_->opt.matcher);
  {
    std::lock_guard lock(impl_->timing_mutex);
    impl_->disparity.searched += d.limit_searched;
    impl_->disparity.at_limit += d.limit_hits;
  }
  const InverseDepthMap inv = DisparityToInverseDepth(d, impl_->model);
  // Dense depth on flat pixels adds tracking and mapping work but little information: keep the
  // pixels whose 3x3 maximum gradient reaches dense_min_gradient (as the map's own min_use_grad).
  cv::Mat keep;
  if (impl_->opt.dense_matcher && impl_->opt.dense_min_gradient > 0) {
    cv::Mat gx, gy, mag;
    cv::Sobel(left_rect, gx, CV_32F, 1, 0, 1, 0.5);  // central differences / 2
    cv::Sobel(left_rect, gy, CV_32F, 0, 1, 1, 0.5);
    cv::magnitude(gx, gy, mag);
    cv::dilate(mag, mag, cv::Mat());
    keep = mag >= impl_->opt.dense_min_gradient;
  }
  DepthMeasurementImage m;
  m.idepth = ImageF(inv.idepth.cols, inv.idepth.rows, 0.f);
  m.var = ImageF(inv.idepth.cols, inv.idepth.rows, 0.f);
  for (int y = 0; y < inv.idepth.rows; ++y) {
    const float* r = inv.idepth.ptr<float>(y);
    const float* v = inv.variance.ptr<float>(y);
    const std::uint8_t* k = keep.empty() ? nullptr : keep.ptr<std::uint8_t>(y);
    for (int x = 0; x < inv.idepth.cols; ++x)
      if (std::isfinite(r[x]) && r[x] > 0 && std::isfinite(v[x]) && v[x] > 0 && (!k || k[x])) {
        m.idepth(x, y) = r[x];
        m.var(x, y) = v[x];
      }
  }
  return m;
}

void StereoSlam::NoteSkippedFrames(int n) {
  if (impl_->system) impl_->system->NoteSkippedFrames(n);
}

void StereoSlam::ProcessFrame(double timestamp, const cv::Mat& left, const cv::Mat& right) {
  Impl& s = *impl_;
  SERDP_CHECK_ARG(!left.empty(), "StereoSlam::ProcessFrame: empty left image");
  SERDP_CHECK_ARG(s.opt.mono || !right.empty(), "StereoSlam::ProcessFrame: empty right image in stereo mode");
  const bool seed = s.opt.mono && s.opt.mono_stereo_init && s.frames == 0;
  SERDP_CHECK_ARG(!seed || !right.empty(), "StereoSlam::ProcessFrame: mono_stereo_init needs the first right image");
  const auto t0 = Clock::now();
  const bool measure =
      seed || (!s.opt.mono &&
               (s.frames == 0 || (s.opt.stereo_every_n_frames > 0 && s.frames % s.opt.stereo_every_n_frames == 0)));
  // Real time: the right image is rectified and matched on the mapping thread, and only if the
  // mapping takes this frame; the tracking path rectifies the left image alone.
  const bool defer = measure && s.realtime && s.frames > 0;
  // The right view in the tracking (tracking_right_view) needs it on every frame.
  const bool right_view = !s.opt.mono && s.opt.tracking_right_view;
  const bool need_right = seed || right_view || (!s.opt.mono && !defer);
  cv::Mat lr, rr;
  s.rectifier.Rectify(Grey(left), need_right ? Grey(right) : cv::Mat(), &lr, need_right ? &rr : nullptr);
  const double t_rect = MsSince(t0);
  FrameInput in;
  in.timestamp = timestamp;
  const double sigma = s.opt.illumination_sigma_px * lr.cols / 320.0;
  const int mean_k = s.realtime ? s.opt.realtime_illumination_mean_downsample : s.opt.illumination_mean_downsample;
  const double blur_px = s.opt.mono ? 0.0 : s.opt.tracking_blur_px * lr.cols / 320.0;
  // One pyramid unless the blur is the tracking's alone (tracking_blur_maps false).
  const bool split = !s.opt.tracking_blur_maps;
  auto images = [&](const cv::Mat& grey8, double blur, cv::Mat* mapping, cv::Mat* tracking) {
    SlamImages im = NormalisedImages(grey8, sigma, blur, split, mean_k);
    *mapping = im.mapping;
    *tracking = im.tracking;
  };
  const auto tn = Clock::now();
  images(lr, blur_px, &in.image, &in.tracking_image);
  double t_norm = MsSince(tn);
  double t_stereo = -1;
  if (defer) {
    cv::Mat rg = need_right ? rr : Grey(right);
    if (rg.data == right.data) rg = rg.clone();  // the caller may reuse its buffer
    in.measure = [this, lr, rg, rectified = need_right] {
      const auto t1 = Clock::now();
      cv::Mat r = rg;
      if (!rectified) impl_->rectifier.Rectify(cv::Mat(), rg, nullptr, &r);
      auto m = std::make_shared<const DepthMeasurementImage>(Measure(lr, r));
      const double ms = MsSince(t1);
      std::lock_guard lock(impl_->timing_mutex);
      impl_->stereo_ms += ms;
      ++impl_->stereo_frames;
      return m;
    };
  } else if (measure) {
    const auto t1 = Clock::now();
    in.measurements = std::make_shared<const DepthMeasurementImage>(Measure(lr, rr));
    t_stereo = MsSince(t1);
  }
  // Frames without a measurement keep the right image for the keyframe extension, which
  // matches Frame::image (the mapping's) against it: both normalised alike. The right view is
  // tracked, so it gets the tracking's image.
  if (!s.opt.mono && (!measure || right_view)) {
    const auto tr = Clock::now();
    images(rr, !split || right_view ? blur_px : 0.0, &in.right, &in.right_tracking);
    t_norm += MsSince(tr);
  }
  {
    std::lock_guard lock(s.timing_mutex);
    s.rectify_ms += t_rect;
    s.normalise_ms += t_norm;
    if (t_stereo >= 0) {
      s.stereo_ms += t_stereo;
      ++s.stereo_frames;
    }
  }
  ++s.frames;
  if (s.boot)
    s.BootTrack(in, lr);
  else
    s.system->TrackFrame(in);
  const double latency = MsSince(t0);
  std::lock_guard lock(s.timing_mutex);
  s.latency_ms.push_back(static_cast<float>(latency));
}

void StereoSlam::Impl::BootTrack(const FrameInput& in, const cv::Mat& grey8) {
  const auto t0 = Clock::now();
  boot_frames.push_back(in);
  const bool full = static_cast<int>(boot_frames.size()) >= opt.mono_init_max_frames;
  std::shared_ptr<const DepthMeasurementImage> seed;
  bool done = full;
  if (two_view) {
    if (two_view->Add(grey8)) {
      seed = std::make_shared<const DepthMeasurementImage>(two_view->depth());
      init_pair_frame = two_view->second_index();
      spdlog::info("stereo_slam: mono two-view initialisation: {}", two_view->Describe());
      done = true;
    } else if (full) {
      WarnNoPair();
    }
  } else {
    boot->TrackFrame(in);
    if (!done && opt.mono_bootstrap_baseline > 0) {
      const Trajectory t = boot->GetTrajectory();
      const auto kd = boot->GetKeyframeDepthMaps();
      const double mean_depth = kd.empty() ? 1.0 : 1.0 / kd.front().depth->mean_idepth;
      done = !t.empty() && t.back().p.norm() >= opt.mono_bootstrap_baseline * mean_depth;
    }
    if (done) seed = BootstrapSeed();
  }
  {
    std::lock_guard lock(timing_mutex);
    init_ms += MsSince(t0);
  }
  if (done) Start(seed);
}

std::shared_ptr<const DepthMeasurementImage> StereoSlam::Impl::BootstrapSeed() {
  boot->Finish();
  const auto kd = boot->GetKeyframeDepthMaps();
  if (kd.empty()) return nullptr;
  const int n = static_cast<int>(kd.size());
  const int k = std::clamp(opt.mono_bootstrap_keyframe < 0 ? n - 2 : opt.mono_bootstrap_keyframe, 0, n - 1);
  const KeyframeDepthMap& m = kd[static_cast<size_t>(k)];
  init_pair_frame = m.pose.frame_id;
  spdlog::info("stereo_slam: mono bootstrap: {} frames, {} keyframes; seeding frame 0 from keyframe {} (frame {})",
               boot_frames.size(), n, k, m.pose.frame_id);
  return std::make_shared<const DepthMeasurementImage>(
      WarpInverseDepth(m.camera, m.depth->idepth[0], m.depth->var[0], camera, m.pose.world_from_kf, true));
}

void StereoSlam::Impl::Start(std::shared_ptr<const DepthMeasurementImage> seed) {
  const auto t0 = Clock::now();
  system = std::make_unique<SlamSystem>(camera, opt.slam, observer);
  for (size_t i = 0; i < boot_frames.size(); ++i) {
    FrameInput f = boot_frames[i];
    if (i == 0) f.measurements = seed;
    system->TrackFrame(f);
  }
  init_frames = static_cast<int>(boot_frames.size());
  boot_frames.clear();
  boot.reset();
  two_view.reset();
  std::lock_guard lock(timing_mutex);
  init_ms += MsSince(t0);
}

void StereoSlam::Finish() {
  Impl& s = *impl_;
  if (s.boot && !s.boot_frames.empty()) {
    if (s.two_view) s.WarnNoPair();
    s.Start(s.two_view ? nullptr : s.BootstrapSeed());
  }
  impl_->Sys().Finish();
}

Trajectory StereoSlam::GetTrajectory() const {
  Trajectory t = impl_->Sys().GetTrajectory();
  for (auto& p : t) p = StampedPose::From(p.t, impl_->ToCam(p.Pose()));
  return t;
}

Trajectory StereoSlam::GetKeyframeTrajectory() const {
  Trajectory t;
  for (const auto& k : impl_->Sys().GetKeyframePoses())
    t.push_back(StampedPose::From(k.timestamp, impl_->ToCam(k.world_from_kf.Rigid().Isometry())));
  return t;
}

std::vector<StereoSlam::KeyframeDepth> StereoSlam::GetKeyframeDepthMaps() const {
  std::vector<KeyframeDepth> out;
  Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
  r.linear() = impl_->R_rect;
  for (auto& k : impl_->Sys().GetKeyframeDepthMaps())
    out.push_back(
        {k.pose.timestamp, r.inverse() * k.pose.world_from_kf.Rigid().Isometry(), k.camera, std::move(k.depth)});
  return out;
}

std::vector<PoseGraphEdge> StereoSlam::GetGraphEdges() const { return impl_->Sys().GetGraphEdges(); }
std::vector<ConstraintAttempt> StereoSlam::GetConstraintAttempts() const {
  return impl_->Sys().GetConstraintAttempts();
}

std::vector<double> StereoSlam::GetKeyframeScales() const {
  std::vector<double> s;
  for (const auto& k : impl_->Sys().GetKeyframePoses()) s.push_back(k.world_from_kf.scale());
  return s;
}

PointCloud StereoSlam::GetPointCloud() const {
  PointCloud c = impl_->Sys().GetPointCloud();
  const Eigen::Matrix3f Rt = impl_->R_rect.transpose().cast<float>();
  for (auto& p : c) {
    const Eigen::Vector3f q = Rt * Eigen::Vector3f(p.x, p.y, p.z);
    p.x = q.x();
    p.y = q.y();
    p.z = q.z();
  }
  return c;
}

StereoTiming StereoSlam::timing() const {
  StereoTiming t;
  {
    std::lock_guard lock(impl_->timing_mutex);
    t.frames = impl_->frames;
    t.stereo_frames = impl_->stereo_frames;
    t.rectify_ms = t.frames ? impl_->rectify_ms / t.frames : 0;
    t.normalise_ms = t.frames ? impl_->normalise_ms / t.frames : 0;
    t.stereo_ms = t.stereo_frames ? impl_->stereo_ms / t.stereo_frames : 0;
    if (!impl_->latency_ms.empty()) {
      t.latency_p50_ms = Quantile(impl_->latency_ms, 0.5);
      t.latency_p99_ms = Quantile(impl_->latency_ms, 0.99);
    }
  }
  t.slam = impl_->Sys().timing();
  t.init_frames = impl_->init_frames;
  t.init_pair_frame = impl_->init_pair_frame;
  t.init_ms = impl_->init_ms;
  return t;
}

std::string StereoSlam::StatsJson(const HealthReport& health) const {
  const StereoTiming t = timing();
  const auto scales = GetKeyframeScales();
  const double smin = scales.empty() ? 1 : *std::min_element(scales.begin(), scales.end());
  const double smax = scales.empty() ? 1 : *std::max_element(scales.begin(), scales.end());
  const TimingStats& s = t.slam;
  std::ostringstream js;
  js << "\"mono_init\": {\"buffered\": " << t.init_frames << ", \"pair_frame\": " << t.init_pair_frame
     << ", \"ms\": " << JsonNumber(t.init_ms) << "},\n  \"frames_tracked\": " << s.tracked_frames
     << ",\n  \"keyframe_scale_min\": " << JsonNumber(smin) << ",\n  \"keyframe_scale_max\": " << JsonNumber(smax)
     << ",\n  \"tracking_losses\": " << s.frames_lost << ",\n  \"relocalizations\": " << s.relocalizations
     << ",\n  \"mapping_updates\": " << s.mapping_updates << ",\n  \"frames_not_mapped\": " << s.frames_not_mapped
     << ",\n  \"frames_remapped\": " << s.frames_remapped
     << ",\n  \"mapping_priority\": {\"boosts\": " << s.mapping_boosts
     << ", \"denied\": " << (s.mapping_boost_denied ? "true" : "false") << "}"
     << ",\n  \"waits_ms\": {\"tracking_for_mapping\": " << JsonNumber(s.tracking_wait_ms)
     << ", \"mapping_for_tracking\": " << JsonNumber(s.mapping_wait_ms) << "},\n  \"health\": " << health.Json()
     << ",\n  \"disparity\": " << disparity_stats().Json() << ",\n  \"stereo_frames\": " << t.stereo_frames
     << ",\n  \"timing_ms\": {\"rectify\": " << JsonNumber(t.rectify_ms)
     << ", \"normalise\": " << JsonNumber(t.normalise_ms) << ", \"stereo\": " << JsonNumber(t.stereo_ms)
     << ", \"frame_build\": " << JsonNumber(s.frame_build_ms) << ", \"tracking\": " << JsonNumber(s.tracking_ms)
     << ", \"tracking_cpu\": " << JsonNumber(s.tracking_cpu_ms) << ", \"mapping\": " << JsonNumber(s.mapping_ms)
     << ", \"mapping_cpu\": " << JsonNumber(s.mapping_cpu_ms)
     << ", \"keyframe_create\": " << JsonNumber(s.keyframe_create_ms)
     << ", \"keyframe_finalize\": " << JsonNumber(s.keyframe_finalize_ms)
     << ", \"constraint_search\": " << JsonNumber(s.constraint_search_ms)
     << ", \"optimization\": " << JsonNumber(s.optimization_ms)
     << "},\n  \"latency_ms\": {\"p50\": " << JsonNumber(t.latency_p50_ms)
     << ", \"p99\": " << JsonNumber(t.latency_p99_ms) << "}";
  return js.str();
}

std::string DisparityStats::Json() const {
  std::ostringstream o;
  o << "{\"max_px\": " << max_disparity << ", \"min_depth_m\": " << JsonNumber(min_depth_m)
    << ", \"clamped\": " << (clamped ? "true" : "false") << ", \"searched\": " << searched
    << ", \"at_limit\": " << at_limit << ", \"at_limit_share\": " << JsonNumber(AtLimitShare()) << "}";
  return o.str();
}

std::string DisparityStats::Warning() const {
  if (AtLimitShare() <= kWarnShare) return {};
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%.1f %% of the stereo matches sit at the disparity search limit (%d px = %.3f m): parts of the "
                "scene are closer; lower --min-depth (or raise --max-disp), or the scale will be wrong",
                100.0 * AtLimitShare(), max_disparity, min_depth_m);
  return buf;
}

DisparityStats StereoSlam::disparity_stats() const {
  std::lock_guard lock(impl_->timing_mutex);
  return impl_->disparity;
}

std::vector<FrameHealth> StereoSlam::GetFrameHealth() const { return impl_->Sys().GetFrameHealth(); }
HealthReport StereoSlam::GetHealth() const { return impl_->Sys().GetHealth(); }

const RectifiedGeometry& StereoSlam::geometry() const { return impl_->rectifier.Geometry(); }
const StereoSlamOptions& StereoSlam::options() const { return impl_->opt; }

}  // namespace serdp::lsdslam::stereo
