#pragma once
// Blackmagic DeckLink capture backend (optional). Compiled only when the DeckLink SDK
// headers are found (third_party/decklink/include/DeckLinkAPI.h or
// -DSERDP_DECKLINK_SDK_DIR=...); otherwise every call here throws serdp::Error saying so.
// UNTESTED: written from the SDK documentation, no DeckLink card was available.
//
// What it does when compiled:
//  * input: bmdFormat10BitYUV (v210), SDI; format detection when the card supports it
//    (mode "detect"): on a format change the input is restarted at the new mode;
//  * stereo: DeckLink dual-stream 3D (bmdVideoInputDualStream3D with the SDI 3D payload
//    override), left = the frame, right = GetFrameForRightEye; both frames get the same
//    capture time (taken in the callback on the shared clock);
//  * 10-bit stays 10-bit: v210 -> CV_16UC3 BGR (see v210.h), unless keep_10bit = false;
//  * frames flagged "no input source" are dropped and counted ("no_input_signal"); a full
//    callback queue drops and counts ("queue_full") instead of blocking the driver thread;
//  * camera control: the output of the same card plays a blank 10-bit frame per frame
//    period and carries queued bmsdi command groups in VANC line 16 (DID 0x51, SDID 0x53),
//    one group per output frame (bmsdi::EncodeVancLine builds the line).
#include <memory>
#include <string>
#include <vector>

#include "blackmagic/capture_source.h"

namespace serdp::blackmagic {

struct DeckLinkOptions {
  SourceOptions capture;  // capture.stereo selects dual-stream 3D; clock for timestamps
  int card = 0;           // index in the DeckLink iterator order (see ListDeckLinkCards)
  // Input mode: "detect" (default; needs format detection), "1080p25", "1080p2997",
  // "1080p30", "1080p50", "1080p5994", "1080p60", "2160p25", "2160p2997", "2160p30".
  std::string mode = "detect";
  bool keep_10bit = true;      // deliver CV_16UC3 (true) or 8-bit BGR (false)
  size_t queue_frames = 8;     // frames buffered between the driver callback and Read()
  bool camera_control = true;  // enable the SDI output for VANC camera control

  void Validate() const;
};

// True when this build includes the DeckLink backend.
bool DeckLinkCompiled();

// "N: model name" per card; empty when none (or not compiled).
std::vector<std::string> ListDeckLinkCards();

// Opens card N. Throws serdp::Error when not compiled, no such card, or the mode/3D setup
// is not supported. The returned source's camera_control() sends through VANC.
std::unique_ptr<CaptureSource> OpenDeckLink(const DeckLinkOptions& options);

}  // namespace serdp::blackmagic
