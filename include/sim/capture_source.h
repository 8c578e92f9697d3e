#pragma once
// The simulated sensor head (library `sim`) as a capture source: stereo frame k is due at
// head.FrameTime(k) on the shared clock; Read waits for that time (interruptible by Stop),
// renders the pair and stamps both frames with it. When rendering falls behind real time,
// frames that are already overdue are skipped and counted ("render_late"), as a camera would
// lose them. Available when blackmagic is built with
// sim (BLACKMAGIC_HAVE_SIM); OpenSource("sim") builds a default head.
//
// camera_control(): the simulator's render settings are fixed at construction, so packets
// are decoded, logged and collected, not applied (see docs/recorder.md).
#include <memory>

#include "blackmagic/capture_source.h"

namespace serdp::sim {
class SensorHead;
}

namespace serdp::blackmagic {

// True when this build links the simulator.
bool SimCompiled();

// Frames from `head` (shared: the same head can feed an oculus::SimulatorServer through
// MakePingSource()). stereo = false delivers the left camera only. options.realtime = false
// renders as fast as possible (timestamps unchanged). Throws Error when not compiled.
std::unique_ptr<CaptureSource> OpenSimCamera(std::shared_ptr<sim::SensorHead> head, const SourceOptions& options);

// A default tank head with cameras of options.size (default 640x480) at options.fps
// (default 30) on options.clock, then OpenSimCamera.
std::unique_ptr<CaptureSource> OpenDefaultSimCamera(const SourceOptions& options);

}  // namespace serdp::blackmagic
