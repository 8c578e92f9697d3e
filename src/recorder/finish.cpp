// The end of a run, after the threads stopped: close (finalize) the file, write the ground
// truth, and gather every counter into the summary.
#include <spdlog/spdlog.h>

#include <algorithm>

#include "pipeline.h"

namespace serdp::recorder {

namespace fs = std::filesystem;
namespace ve = serdp::videoencoder;

namespace {
void AddWriterDrops(const std::string& prefix, const ve::TrackStats& t, std::map<std::string, int64_t>* drops) {
  for (int r = 0; r < static_cast<int>(ve::DropReason::kCount); ++r)
    if (t.dropped[r])
      (*drops)[prefix + ve::ToString(static_cast<ve::DropReason>(r))] += static_cast<int64_t>(t.dropped[r]);
}
}  // namespace

void Recorder::Impl::GatherDrops(const ve::WriterStats* st, std::map<std::string, int64_t>* drops) {
  if (st) {
    for (const auto& t : st->video) AddWriterDrops("writer_" + t.title + "_", t, drops);
    AddWriterDrops("writer_sonar_", st->sonar, drops);
  }
  if (dropped_queue_full.load()) (*drops)["capture_queue_full"] = dropped_queue_full.load();
  if (dropped_bad_frame.load()) (*drops)["bad_frame"] = dropped_bad_frame.load();
  const auto ps = capture->pairing_stats();
  if (ps.unpaired[0]) (*drops)["unpaired_left"] = ps.unpaired[0];
  if (ps.unpaired[1]) (*drops)["unpaired_right"] = ps.unpaired[1];
  if (ps.late[0]) (*drops)["late_left"] = ps.late[0];
  if (ps.late[1]) (*drops)["late_right"] = ps.late[1];
  for (const auto& [reason, n] : capture->source_stats().drops)
    if (n) (*drops)["source_" + reason] = n;
}

RecorderSummary Recorder::Impl::Finish() {
  const Timestamp end = clock->Now();
  RecorderSummary s;
  {
    std::lock_guard l(state_mutex);
    s.stop_reason = stop_reason;
    s.error = stop_error;
  }
  s.file = path.string();
  s.camera = info.name;
  s.stereo = info.cameras == 2;
  s.track_names = track_names;
  s.samples_captured = captured.load();
  s.max_pair_skew_ms = static_cast<double>(max_skew_ns.load()) * 1e-6;
  auto w = Writer();
  if (w) {
    s.duration_s = RecSeconds(end);
    ve::WriterStats st;
    try {
      st = w->Close();
      s.finalized = true;
    } catch (const std::exception& e) {
      // The writer keeps the fragmented file readable (and removes its own temporaries).
      st = w->Stats();
      spdlog::error("finishing {}: {}", path.string(), e.what());
      if (s.error.empty()) s.error = e.what();
      if (s.stop_reason != StopReason::kWriteError && s.stop_reason != StopReason::kDiskLow)
        s.stop_reason = StopReason::kWriteError;
    }
    for (const auto& t : st.video) s.frames_written.push_back(static_cast<int64_t>(t.written));
    s.pings_written = static_cast<int64_t>(st.sonar.written);
    GatherDrops(&st, &s.drops);
    std::error_code ec;
    s.file_bytes = static_cast<int64_t>(fs::file_size(path, ec));
    if (head) {
      try {
        const bool short_file =
            !s.finalized || s.stop_reason == StopReason::kWriteError || s.stop_reason == StopReason::kDiskLow;
        s.ground_truth_poses = WriteGroundTruth(short_file);
        s.ground_truth = GroundTruthPath(path).string();
      } catch (const std::exception& e) {
        spdlog::error("cannot write the ground truth: {}", e.what());
        if (s.error.empty()) s.error = e.what();
      }
    }
  } else {
    s.file.clear();
    s.track_names.clear();
  }
  if (!w) GatherDrops(nullptr, &s.drops);
  {
    std::lock_guard l(sonar_mutex);
    s.pings_received = pings_received;
    s.pings_not_recording = pings_not_recording;
    s.sonar_gaps = gaps;
    s.sonar_disconnects = disconnects;
    if (w && opt.sonar != "none") {
      const Timestamp last = last_ping ? *last_ping : Timestamp(record_start_ns.load());
      // End of the recording window (pings after it are not recorded): the stop request, or
      // start + duration.
      Timestamp window_end = end;
      {
        std::lock_guard sl(state_mutex);
        if (stop_ns > 0) window_end = Timestamp(std::min(window_end.ns, stop_ns));
      }
      if (opt.duration_s > 0)
        window_end =
            Timestamp(std::min(window_end.ns, record_start_ns.load() + static_cast<int64_t>(opt.duration_s * 1e9)));
      std::string reason = pending_disconnect.empty() ? "no pings at end" : pending_disconnect;
      // A sonar that never connected (--sonar-optional) is a gap however short the recording.
      const bool never = !last_ping && client && client->counters().connects == 0;
      if (never) {
        const auto c = client->counters();
        reason = "sonar never connected" + (c.last_error.empty() ? "" : ": " + c.last_error);
      }
      if (never || window_end - last > static_cast<int64_t>(opt.sonar_gap_s * 1e9))
        s.sonar_gaps.push_back({RecSeconds(last), RecSeconds(window_end), reason});
    }
  }
  if (client) {
    const auto c = client->counters();
    s.sonar_connects = static_cast<int64_t>(c.connects);
    s.sonar_reconnects = static_cast<int64_t>(c.reconnects);
    s.sonar_connect_failures = static_cast<int64_t>(c.connect_failures);
  }
  s.exit_code = StopExitCode(s.stop_reason);
  for (const auto& g : s.sonar_gaps)
    spdlog::warn("sonar gap {:.2f}-{:.2f} s ({:.2f} s): {}", g.start_s, g.end_s, g.end_s - g.start_s, g.reason);
  if (client && s.pings_written == 0)
    spdlog::warn("NO SONAR DATA: 0 pings recorded in {:.1f} s ({} connections, {} failed attempts)", s.duration_s,
                 s.sonar_connects, s.sonar_connect_failures);
  return s;
}

}  // namespace serdp::recorder
