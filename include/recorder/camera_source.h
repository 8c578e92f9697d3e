#pragma once
// The camera specs the recorder accepts. blackmagic's OpenSource knows the hardware and file
// sources; the simulated head belongs to the sim library above it and ROS recordings to the
// input layer above it, so "sim", .mcap and .bag are resolved here.
#include <filesystem>
#include <memory>
#include <string>

#include "blackmagic/capture_source.h"

namespace serdp::recorder {

// sim (a default simulated head, sim::OpenDefaultSimCamera) | FILE.mcap or FILE.bag (also as
// video:FILE; OpenRecordingSource) | anything blackmagic::OpenSource takes (folder:DIR,
// euroc:DIR, video:FILE[,FILE2], v4l2:DEV[,DEV2], decklink[:N]).
// Throws like blackmagic::OpenSource (InvalidArgument, IoError, Error).
std::unique_ptr<blackmagic::CaptureSource> OpenCameraSource(const std::string& spec,
                                                            const blackmagic::SourceOptions& options);

// The image topics of a ROS recording (input::Open: an .mcap with ROS 2 messages, a ROS 1
// .bag, default topics of docs/ros.md), left and right paired by header stamp with the
// input layer's pairing rule; frames at their recorded offsets from the first one (paced
// when options.realtime), resized to options.size when given. IoError when the file is
// missing or has fewer camera topics than options.stereo needs, FormatError when malformed.
std::unique_ptr<blackmagic::CaptureSource> OpenRecordingSource(const std::filesystem::path& path,
                                                               const blackmagic::SourceOptions& options);

}  // namespace serdp::recorder
