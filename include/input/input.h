#pragma once
// The input layer: one way to open what serdp reads (a serdp / UW-APL .mov, an EuRoC or
// serdp_sim folder, two image folders) and one stream out of it: time-ordered camera frames
// (stereo pairs or mono left frames) and sonar pings (raw Oculus bytes + timestamp), plus what
// the input carries: the stereo calibration, the camera->sonar extrinsic, the ground truth.
// The algorithm libraries (calib, lsdslam/stereo, fusion) take their frames and pings from
// here and never open files of these layouts themselves. See docs/architecture.md.
//
// One stereo pairing rule for every input and the live capture: blackmagic::StereoPairer
// with its default tolerance, |t_left - t_right| <= 1/120 s (the sensor head's
// synchronisation requirement), each frame paired at most once with the closer partner,
// frames without a partner counted (Input::unpaired). Folder inputs pair images of the same
// file name, i.e. the same timestamp (skew 0, inside the rule).
//
// Adding an input kind (a ROS bag, MCAP): one new file in src/input implementing Input, plus
// its line in src/input/kinds.h.
#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/camera.h"
#include "core/sonar_geometry.h"
#include "core/time.h"
#include "core/trajectory.h"
#include "oculus/ping.h"

namespace serdp::input {

// A frame's images before decoding (InputOptions::defer_decode): what its input kind needs
// to decode them later (file paths, encoded packets). Opaque outside the input layer.
class EncodedFrame {
 public:
  virtual ~EncodedFrame() = default;
};

// One capture instant of the cameras.
struct Frame {
  int64_t index = 0;    // left frame number in the input, 0-based (EuRoC: cam0/data.csv row)
  Timestamp t;          // left capture time on the input's clock
  bool stereo = false;  // right holds the partner
  int64_t right_index = -1;
  Timestamp t_right;
  // 8-bit (see ImageMode), as recorded (distorted). Empty when InputOptions::decode is false,
  // or until Input::Decode when `encoded` is set (InputOptions::defer_decode).
  cv::Mat left, right;
  std::shared_ptr<const EncodedFrame> encoded;
};

// One sonar ping as recorded.
struct Ping {
  int64_t index = 0;  // ping number in the input (file order)
  Timestamp t;
  std::shared_ptr<const std::vector<uint8_t>> bytes;  // the raw Oculus message
  // The bytes parsed as an Oculus simple ping result; nullopt (error set) if they are not one.
  std::optional<oculus::PingView> View(std::string* error = nullptr) const {
    return oculus::PingView::TryParse(bytes, error);
  }
};

using Sample = std::variant<Frame, Ping>;

enum class ImageMode {
  kAsRecorded,  // grey or BGR as stored, 16-bit scaled to 8-bit
  kGrey,        // 8-bit grey
  kBgr,         // 8-bit BGR
};

// Topics of a ROS recording (MCAP, ROS 1 bag); empty = the defaults (docs/ros.md): the
// /stereo/{left,right}/image_raw names serdp writes, else a topic with "left" / "right" in
// its name ending in image_raw, image_rect or compressed; sonar /sonar/raw, else /sonar/image,
// else a topic of a sonar type; camera_info beside the image topic.
struct RosTopics {
  std::string left, right, sonar, camera_info;  // camera_info: the left one ("left" -> "right")
};

struct InputOptions {
  RosTopics topics;
  bool frames = true;  // yield camera frames
  bool stereo = true;  // frames are left/right pairs; false: the left camera only (mono)
  bool decode = true;  // false: frames carry timestamps only (fast scans)
  // With decode: frames carry their encoded images (Frame::encoded), decoded by Input::Decode
  // only for the frames a consumer takes. Kinds that cannot defer (see Input::Decode) decode
  // at once and leave Frame::encoded empty.
  bool defer_decode = false;
  bool pings = true;  // yield sonar pings
  ImageMode image = ImageMode::kAsRecorded;
  void Validate() const;
  // The decoded left camera only, no pings (what calibration reads frame by frame).
  static InputOptions LeftImages(ImageMode mode) {
    InputOptions o;
    o.stereo = false;
    o.pings = false;
    o.image = mode;
    return o;
  }
};

// Where the side data of an input lives (the files may not exist). A folder data set:
// calibration.yaml, sonar_extrinsic.yaml, groundtruth.tum beside mav0; X.mov: the files
// X.calibration.yaml, X.sonar_extrinsic.yaml, X.groundtruth.tum beside it (docs/formats.md).
struct InputFiles {
  std::filesystem::path root;  // the data set folder (parent of mav0) or the .mov
  std::filesystem::path calibration, extrinsic, groundtruth;
};

class Input {
 public:
  virtual ~Input() = default;
  // "mov", "sim" (a folder with sonar/pings.csv), "euroc", "folders".
  virtual std::string kind() const = 0;
  virtual std::string Describe() const = 0;
  // Next sample in time order (ties: frames before pings); nullopt at the end.
  virtual std::optional<Sample> Next() = 0;
  // Positions the stream at the first frame and ping with t >= `t`.
  virtual void Seek(Timestamp t) = 0;
  // Frames the stream will yield (pairs when stereo), -1 when unknown before reading.
  virtual int64_t frame_count() const { return -1; }
  // Camera streams in the input (0, 1 or 2) and whether it has a sonar stream.
  virtual int cameras() const = 0;
  virtual bool has_pings() const = 0;
  // Frames left without a partner so far (stereo), skipped and counted.
  virtual int64_t unpaired() const { return 0; }
  // Messages on topics the input does not read (ROS recordings: other topics, other
  // types), skipped and counted; known once the stream ended.
  virtual int64_t skipped() const { return 0; }
  // Sonar payloads the container could not deliver (skipped); parse failures of delivered
  // pings are the reader's to count (Ping::View).
  virtual int64_t corrupt_pings() const { return 0; }
  // Frames (images) that could not be read or decoded so far: skipped with a warning and
  // counted, never the end of the stream (a job decides how many it can lose). With
  // defer_decode a frame counts when Decode fails, never for a frame that is not decoded.
  virtual int64_t bad_frames() const { return 0; }
  // Decodes a deferred frame's images into frame.left / right (a frame without `encoded` is
  // left as it is); false when they cannot be decoded (warned, counted in bad_frames). Safe to
  // call from another thread than Next(), one call per frame. Deferring kinds: the EuRoC / sim
  // folders, two image folders and a .mov with intra-only (ProRes) tracks (docs/architecture.md).
  virtual bool Decode(Frame& frame) { return frame.encoded == nullptr; }
  // The stereo calibration the input carries: its calibration file when present, else what
  // is embedded (EuRoC sensor.yaml pair, the .mov's serdp_calibration tag).
  virtual std::optional<StereoCalibration> Calibration() const;
  // Wall-clock ns since the Unix epoch at t = 0 of the input's clock, when the input knows it
  // (a serdp .mov's serdp_wall_epoch_ns tag, an MCAP written by serdp); stamps for ROS are
  // t + this epoch.
  virtual std::optional<int64_t> WallEpochNs() const { return std::nullopt; }
  // Sonar-to-camera extrinsic: files().extrinsic when it exists, else what the input embeds.
  virtual std::optional<SonarExtrinsic> Extrinsic() const;
  std::optional<Trajectory> GroundTruth() const;  // files().groundtruth when it exists
  const InputFiles& files() const { return files_; }

 protected:
  InputFiles files_;
};

// Opens INPUT by what it is: a .mov/.mp4 file, or a folder holding mav0/ (or mav0 itself).
// Throws IoError (missing, unreadable, not a known layout), InvalidArgument (a file of
// another kind), FormatError (malformed).
std::unique_ptr<Input> Open(const std::filesystem::path& input, const InputOptions& options = {});

// Two folders of images paired by file name (sorted). Timestamps: the file stem as integer
// nanoseconds when every left stem is all digits (EuRoC/sim naming), else index / fps.
std::unique_ptr<Input> OpenFolderPair(const std::filesystem::path& left_dir, const std::filesystem::path& right_dir,
                                      double fps = 30.0, const InputOptions& options = {});

}  // namespace serdp::input
