#pragma once
// The camera specs the recorder accepts. blackmagic's OpenSource knows the hardware and file
// sources; the simulated head belongs to the sim library above it, so "sim" is resolved here.
#include <memory>
#include <string>

#include "blackmagic/capture_source.h"

namespace serdp::recorder {

// sim (a default simulated head, sim::OpenDefaultSimCamera) | anything blackmagic::OpenSource
// takes (folder:DIR, euroc:DIR, video:FILE[,FILE2], v4l2:DEV[,DEV2], decklink[:N]).
// Throws like blackmagic::OpenSource (InvalidArgument, IoError, Error).
std::unique_ptr<blackmagic::CaptureSource> OpenCameraSource(const std::string& spec,
                                                            const blackmagic::SourceOptions& options);

}  // namespace serdp::recorder
