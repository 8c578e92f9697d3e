#pragma once
// Recorder::Impl: the state the capture, feeder, sonar io and supervising threads share.
// pipeline.cpp: the threads' loops and the writer; sim_head.cpp: the embedded simulated head
// and sonar simulator; supervisor.cpp: Run (supervision, status line, shutdown, summary).
#include <opencv2/core.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "blackmagic/camera_keys.h"
#include "blackmagic/capture_source.h"
#include "core/bounded_queue.h"
#include "core/time.h"
#include "oculus/client.h"
#include "oculus/fan_image.h"
#include "oculus/simulator.h"
#include "recorder/recorder.h"
#include "sim/sensor_head.h"
#include "videoencoder/writer.h"

namespace serdp::recorder {

struct Recorder::Impl {
  RecorderOptions opt;
  Clock* clock = &SteadyClock::Instance();
  std::filesystem::path path;
  std::filesystem::path status_dir;  // the output directory (disk free)
  bool ran = false;
  // Live view (live.cpp): true once Run opened the sources (capture, client, queue are set and
  // stay until destruction), false again once Run is finishing.
  std::atomic<bool> sources_open{false};

  // Embedded simulated head (sim_head.cpp).
  std::shared_ptr<sim::SensorHead> head;
  std::unique_ptr<oculus::SimulatorServer> sim_server;
  oculus::SimulatorOptions sim_server_options;
  bool sim_server_configured = false;
  uint16_t sim_data_port = 0;

  std::unique_ptr<blackmagic::CaptureSource> injected_source;
  std::unique_ptr<blackmagic::SynchronizedCapture> capture;
  blackmagic::SourceInfo info;
  std::unique_ptr<oculus::Client> client;
  std::unique_ptr<blackmagic::CollectingCameraControl> fallback_control;
  std::unique_ptr<blackmagic::CameraKeyController> keys;

  std::mutex writer_mutex;  // guards creation of `writer`
  std::shared_ptr<videoencoder::MovWriter> writer;
  std::vector<std::string> track_names;

  std::unique_ptr<BoundedQueue<blackmagic::CaptureSample>> queue;
  std::vector<Timestamp> gt_frame_times;  // capture times of the left frames the writer took (feed thread)

  // Stop / record state.
  std::mutex state_mutex;
  std::condition_variable state_cv;
  bool stop = false;
  int64_t stop_ns = 0;  // clock time of the first stop request
  StopReason stop_reason = StopReason::kNone;
  std::string stop_error;
  std::atomic<bool> recording{false};
  std::atomic<int64_t> record_start_ns{0};
  std::atomic<bool> start_requested{false};

  // Capture counters.
  std::atomic<int64_t> captured{0};
  std::atomic<int64_t> dropped_queue_full{0};
  std::atomic<int64_t> dropped_bad_frame{0};
  std::atomic<int64_t> max_skew_ns{0};

  // Sonar state (io thread vs main).
  std::mutex sonar_mutex;
  int64_t pings_received = 0;
  int64_t pings_not_recording = 0;
  std::optional<Timestamp> last_ping;
  std::string pending_disconnect;
  std::vector<SonarGap> gaps;
  int64_t disconnects = 0;

  // Preview.
  std::mutex preview_mutex;
  std::vector<cv::Mat> preview_frames;
  Timestamp preview_t;
  int64_t preview_sequence = 0;
  oculus::SharedBytes preview_ping;
  Timestamp preview_ping_t;
  int64_t preview_ping_sequence = 0;
  std::unique_ptr<oculus::FanImageRenderer> fan;

  // pipeline.cpp
  void RequestStop(StopReason reason, const std::string& error = "");
  bool Stopping();
  double RecSeconds(Timestamp t) const { return static_cast<double>(t.ns - record_start_ns.load()) * 1e-9; }
  std::shared_ptr<videoencoder::MovWriter> Writer();
  void OpenCamera();
  void OpenSonar();
  // Waits for the sonar's first connection (sonar_connect_wait_s): NoInputError if none, or a
  // warning with sonar_optional.
  void WaitForSonar();
  void OnPing(const oculus::Ping& p);  // io thread
  void StartRecording();
  void ToggleRecording();
  void CaptureLoop();  // capture thread
  void FeedLoop();     // feeder thread
  // Any sample the writer failed to write means the file can no longer grow.
  std::optional<std::string> WriterFailure(const videoencoder::WriterStats& st) const;
  void ShowPreview();

  // sim_head.cpp
  // The simulated head of options.camera == "sim" (size, fps, sim_trajectory) and its source.
  std::unique_ptr<blackmagic::CaptureSource> OpenSimHead(const blackmagic::SourceOptions& so);
  void StartSimSonar();  // (re)starts the embedded Oculus simulator on loopback
  // The head's calibration and sonar extrinsic beside the file and (calibration) into it.
  void WriteSimCalibration(videoencoder::WriterOptions* wo);
  // X.groundtruth.tum: one left-camera pose per recorded left frame; returns the pose count.
  // from_file: only the frames the file holds (read back from it), after a write error.
  int64_t WriteGroundTruth(bool from_file);

  // finish.cpp: the drops by reason the summary and the live status report.
  void GatherDrops(const videoencoder::WriterStats* st, std::map<std::string, int64_t>* drops);

  // supervisor.cpp
  void Supervise(const std::filesystem::path& out_dir);  // until a stop condition
  RecorderSummary Finish();                              // shutdown and the summary
};

}  // namespace serdp::recorder
