// The recorder's live view: status snapshots, the latest frames and ping, and the controls the
// operator's station calls from its own threads while Run runs.
#include <spdlog/spdlog.h>

#include <filesystem>

#include "core/error.h"
#include "num.h"
#include "pipeline.h"

namespace serdp::recorder {

namespace fs = std::filesystem;

void Recorder::StartRecording() {
  if (!impl_->recording.load()) impl_->ToggleRecording();
}

void Recorder::PauseRecording() {
  if (impl_->recording.load()) impl_->ToggleRecording();
}

LiveStatus Recorder::Status() const {
  Impl& m = *impl_;
  LiveStatus s;
  if (!m.sources_open.load()) return s;
  s.running = true;
  s.recording = m.recording.load();
  int64_t stop_ns = 0;
  {
    std::lock_guard l(m.state_mutex);
    s.stopping = m.stop;
    stop_ns = m.stop_ns;
  }
  s.camera = m.info.name;
  s.cameras = m.info.cameras;
  s.size = m.info.size;
  s.fps = m.info.fps;
  s.samples_captured = m.captured.load();
  if (m.queue) {
    s.capture_queue = static_cast<int64_t>(m.queue->size());
    s.capture_queue_capacity = static_cast<int64_t>(m.queue->capacity());
  }
  auto w = m.Writer();
  videoencoder::WriterStats st;
  if (w) {
    st = w->Stats();
    s.file = m.path.string();
    s.record_start_ns = m.record_start_ns.load();
    s.duration_s = m.RecSeconds(s.stopping ? Timestamp(stop_ns) : m.clock->Now());
    for (const auto& t : st.video) {
      s.track_names.push_back(t.title);
      s.frames.push_back(static_cast<int64_t>(t.added));
    }
    s.pings_written = static_cast<int64_t>(st.sonar.written);
    std::error_code ec;
    s.file_bytes = static_cast<int64_t>(fs::file_size(m.path, ec));
    if (ec) s.file_bytes = 0;
  }
  m.GatherDrops(w ? &st : nullptr, &s.drops);
  s.disk_free_bytes = detail::FreeBytes(m.status_dir);
  s.sonar = m.client != nullptr;
  if (m.client) {
    s.sonar_connected = m.client->connected();
    s.sonar_address = m.client->sonar_address();
  }
  std::lock_guard l(m.sonar_mutex);
  s.pings_received = m.pings_received;
  s.sonar_gaps = static_cast<int64_t>(m.gaps.size());
  s.sonar_disconnects = m.disconnects;
  return s;
}

std::vector<cv::Mat> Recorder::LatestFrames(Timestamp* t, int64_t* sequence) const {
  std::lock_guard l(impl_->preview_mutex);
  if (t) *t = impl_->preview_t;
  if (sequence) *sequence = impl_->preview_sequence;
  return impl_->preview_frames;
}

oculus::SharedBytes Recorder::LatestPing(Timestamp* t, int64_t* sequence) const {
  std::lock_guard l(impl_->preview_mutex);
  if (t) *t = impl_->preview_ping_t;
  if (sequence) *sequence = impl_->preview_ping_sequence;
  return impl_->preview_ping;
}

void Recorder::SendCameraControl(const std::vector<uint8_t>& command_group) {
  Impl& m = *impl_;
  SERDP_CHECK_THROW(m.sources_open.load(), Error, "camera control: the camera is not open");
  blackmagic::CheckCommandGroup(command_group);
  blackmagic::CameraControlOutput* out = m.capture->source().camera_control();
  if (!out) out = m.fallback_control.get();
  out->Send(command_group);
}

bool Recorder::has_sonar() const { return impl_->sources_open.load() && impl_->client != nullptr; }

oculus::FireConfig Recorder::SonarConfig() const {
  SERDP_CHECK_THROW(has_sonar(), Error, "no sonar");
  return impl_->client->config();
}

void Recorder::SetSonarConfig(const oculus::FireConfig& config) {
  SERDP_CHECK_THROW(has_sonar(), Error, "no sonar");
  impl_->client->SetConfig(config);
  spdlog::info("sonar configuration: {}", oculus::ToString(config));
}

}  // namespace serdp::recorder
