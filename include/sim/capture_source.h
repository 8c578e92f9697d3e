#pragma once
// The simulated sensor head as a blackmagic capture source (sim sits above blackmagic and
// implements its interface; blackmagic itself knows nothing of the simulator): stereo frame k
// is due at head.FrameTime(k) on the shared clock; Read waits for that time (interruptible by
// Stop), renders the pair and stamps both frames with it. When rendering falls behind real
// time, frames that are already overdue are skipped and counted ("render_late"), as a camera
// would lose them.
//
// camera_control(): the simulator's render settings are fixed at construction, so packets
// are decoded, logged and collected, not applied (see docs/recorder.md).
#include <opencv2/core.hpp>

#include <memory>

#include "blackmagic/capture_source.h"
#include "sim/sensor_head.h"

namespace serdp::sim {

// The head a capture source renders: cameras of `size` (empty: the rig's 640x480) at `fps`
// (0: the rig's 30), a cheaper scene than the defaults (4 mm texels, 16 elevation rays per
// sonar beam: recording tests, not rendering fidelity), and realtime = false because the
// capture source paces itself (interruptibly). Motion: the default gantry orbit.
SensorHeadOptions CaptureHeadOptions(cv::Size size = {}, double fps = 0);

// Frames from `head` (shared: the same head can feed an oculus::SimulatorServer through
// MakePingSource()). stereo = false delivers the left camera only. options.realtime = false
// renders as fast as possible (timestamps unchanged).
std::unique_ptr<blackmagic::CaptureSource> OpenSimCamera(std::shared_ptr<SensorHead> head,
                                                         const blackmagic::SourceOptions& options);

// A head of CaptureHeadOptions(options.size, options.fps) on options.clock, then OpenSimCamera.
std::unique_ptr<blackmagic::CaptureSource> OpenDefaultSimCamera(const blackmagic::SourceOptions& options);

}  // namespace serdp::sim
