// AssessHealth's rules on hand-made frame records (docs/lsdslam.md, "Tracking health").
#include "lsdslam/health.h"

#include <gtest/gtest.h>

namespace serdp::lsdslam {
namespace {

using V = HealthVerdict;

FrameHealth Good(int id, int kf) {
  FrameHealth f;
  f.frame_id = id;
  f.keyframe_id = kf;
  f.timestamp = 0.1 * id;
  f.residual = 1.5f;
  f.inlier_share = 0.99f;
  f.point_usage = 0.9f;
  f.depth_coverage = 0.5f;
  return f;
}

KeyframeHealth Kf(int id, int frame, std::vector<int> linked = {}) {
  KeyframeHealth k;
  k.keyframe_id = id;
  k.frame_id = frame;
  k.timestamp = 0.1 * frame;
  k.linked = std::move(linked);
  return k;
}

// 12 frames, keyframes every 4 frames (0, 4, 8), chained by odometry edges.
struct Chain {
  std::vector<FrameHealth> frames;
  std::vector<KeyframeHealth> kfs{Kf(0, 0, {1}), Kf(1, 4, {0, 2}), Kf(2, 8, {1})};
  Chain() {
    for (int i = 0; i < 12; ++i) frames.push_back(Good(i, i / 4));
  }
};

TEST(Health, AllGoodIsOk) {
  Chain r;
  const HealthReport h = AssessHealth(r.frames, r.kfs, Options{});
  EXPECT_EQ(h.verdict, V::kOk);
  EXPECT_EQ(h.frames_ok, 12);
  EXPECT_TRUE(h.segments.empty());
  EXPECT_TRUE(h.Warning().empty());
  ASSERT_EQ(h.frame_verdicts.size(), 12u);
}

TEST(Health, FrameCriteriaInOrder) {
  Options o;
  FrameHealth f = Good(0, 0);
  EXPECT_EQ(FrameCriterion(f, o), nullptr);
  f.dropped_before = o.health_max_frame_gap + 1;
  EXPECT_STREQ(FrameCriterion(f, o), "frame gap");
  f.residual = o.health_max_residual * 2;
  EXPECT_STREQ(FrameCriterion(f, o), "residual");
  f.inlier_share = o.health_min_inlier_share / 2;
  EXPECT_STREQ(FrameCriterion(f, o), "inlier share");
  EXPECT_TRUE(DepthRatioBad(1.0f + 2 * o.health_max_depth_ratio_error, o));
  EXPECT_FALSE(DepthRatioBad(NAN, o));
}

// A degraded segment (frames 3-5, keyframe 1 made inside it) that no later keyframe links
// across: keyframe 1's frames are tainted, and the drift stays in everything after.
TEST(Health, DriftAfterAnUnanchoredSegment) {
  Chain r;
  for (int i = 3; i <= 5; ++i) r.frames[static_cast<size_t>(i)].inlier_share = 0.5f;
  const HealthReport h = AssessHealth(r.frames, r.kfs, Options{});
  EXPECT_EQ(h.verdict, V::kDegraded);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(h.frame_verdicts[static_cast<size_t>(i)], V::kOk) << i;
  for (int i = 3; i < 12; ++i) EXPECT_EQ(h.frame_verdicts[static_cast<size_t>(i)], V::kDegraded) << i;
  ASSERT_EQ(h.segments.size(), 1u);
  EXPECT_EQ(h.segments[0].first_frame, 3);
  EXPECT_EQ(h.segments[0].last_frame, 11);
  EXPECT_EQ(h.segments[0].reason, "drift since a degraded segment");  // 4 of its 9 frames
  EXPECT_EQ(h.frames_ok, 3);
  EXPECT_EQ(h.frames_degraded, 9);
}

// The same segment with a loop edge from keyframe 2 back to keyframe 0: the later frames are ok.
TEST(Health, LinkAcrossTheSegmentAnchorsWhatFollows) {
  Chain r;
  r.kfs[2].linked.push_back(0);
  for (int i = 3; i <= 5; ++i) r.frames[static_cast<size_t>(i)].inlier_share = 0.5f;
  const HealthReport h = AssessHealth(r.frames, r.kfs, Options{});
  for (int i = 3; i < 8; ++i) EXPECT_EQ(h.frame_verdicts[static_cast<size_t>(i)], V::kDegraded) << i;
  for (int i = 8; i < 12; ++i) EXPECT_EQ(h.frame_verdicts[static_cast<size_t>(i)], V::kOk) << i;
  ASSERT_EQ(h.segments.size(), 1u);
  EXPECT_EQ(h.segments[0].reason, "inlier share");  // 3 of 5 frames
}

// One bad frame (shorter than a segment) that made keyframe 1 taints the frames tracked on it.
TEST(Health, KeyframeMadeFromADegradedFrame) {
  Chain r;
  r.frames[4].residual = 10.f;
  const HealthReport h = AssessHealth(r.frames, r.kfs, Options{});
  for (int i = 4; i < 8; ++i) EXPECT_EQ(h.frame_verdicts[static_cast<size_t>(i)], V::kDegraded) << i;
  for (int i = 8; i < 12; ++i) EXPECT_EQ(h.frame_verdicts[static_cast<size_t>(i)], V::kOk) << i;
  ASSERT_EQ(h.segments.size(), 1u);
  EXPECT_EQ(h.segments[0].reason, "keyframe made from a degraded frame");
}

TEST(Health, LostRunAndRelocalisedTail) {
  Chain r;
  r.frames[5].lost = r.frames[6].lost = true;
  r.frames[7].relocalized = true;
  r.frames[7].keyframe_id = 0;  // relocalised on keyframe 0, stays there until keyframe 2
  const HealthReport h = AssessHealth(r.frames, r.kfs, Options{});
  EXPECT_EQ(h.verdict, V::kLost);
  EXPECT_EQ(h.frames_lost, 2);
  EXPECT_EQ(h.frame_verdicts[7], V::kDegraded);
  ASSERT_GE(h.segments.size(), 1u);
  EXPECT_EQ(h.segments[0].verdict, V::kLost);
  EXPECT_EQ(h.segments[0].first_frame, 5);
  EXPECT_EQ(h.segments[0].last_frame, 6);
}

TEST(Health, BadKeyframeDepthCheckDegradesItsFrames) {
  Chain r;
  r.kfs[1].depth_ratio = 1.2f;
  r.kfs[1].depth_ratio_points = 100;
  const HealthReport h = AssessHealth(r.frames, r.kfs, Options{});
  EXPECT_EQ(h.depth_checked_keyframes, 1);
  EXPECT_EQ(h.depth_bad_keyframes, 1);
  for (int i = 4; i < 8; ++i) EXPECT_EQ(h.frame_verdicts[static_cast<size_t>(i)], V::kDegraded) << i;
  EXPECT_NE(h.Warning().find("scale suspect"), std::string::npos);
}

// Keyframe 2's depth check covers 5 % of the depth carried over from keyframe 1: the frames on
// both keyframes tracked on depth that stereo did not check (turbid water, docs/lsdslam.md).
TEST(Health, WeakDepthCheckDegradesTheKeyframeAndItsParent) {
  Chain r;
  for (auto& k : r.kfs) k.parent = k.keyframe_id - 1;
  r.kfs[1].depth_check_share = 0.5f;
  r.kfs[2].depth_check_share = 0.05f;
  const HealthReport h = AssessHealth(r.frames, r.kfs, Options{});
  EXPECT_EQ(h.depth_weak_keyframes, 1);
  EXPECT_FLOAT_EQ(static_cast<float>(h.depth_check_share_min), 0.05f);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(h.frame_verdicts[static_cast<size_t>(i)], V::kOk) << i;
  for (int i = 4; i < 12; ++i) EXPECT_EQ(h.frame_verdicts[static_cast<size_t>(i)], V::kDegraded) << i;
  ASSERT_EQ(h.segments.size(), 1u);
  EXPECT_EQ(h.segments[0].reason, "depth unchecked by stereo");
  EXPECT_NE(h.Warning().find("scale unchecked"), std::string::npos);
  EXPECT_TRUE(DepthCheckWeak(0.1f, Options{}));
  EXPECT_FALSE(DepthCheckWeak(0.2f, Options{}));
  EXPECT_FALSE(DepthCheckWeak(NAN, Options{}));
}

}  // namespace
}  // namespace serdp::lsdslam
