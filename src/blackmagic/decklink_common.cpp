// Parts of the DeckLink backend that need no SDK: options, and the stubs used when the SDK
// is absent.
#include "blackmagic/decklink.h"
#include "core/error.h"

namespace serdp::blackmagic {

void DeckLinkOptions::Validate() const {
  capture.Validate();
  SERDP_CHECK_ARG(card >= 0, "DeckLinkOptions.card must be >= 0, got ", card);
  SERDP_CHECK_ARG(queue_frames >= 1, "DeckLinkOptions.queue_frames must be >= 1");
  static const char* kModes[] = {"detect",    "1080p25", "1080p2997", "1080p30",   "1080p50",
                                 "1080p5994", "1080p60", "2160p25",   "2160p2997", "2160p30"};
  bool known = false;
  for (const char* m : kModes) known = known || mode == m;
  SERDP_CHECK_ARG(known, "DeckLinkOptions.mode '", mode, "' unknown (detect, 1080p25, 1080p2997, 1080p30, ...)");
}

#ifndef SERDP_HAVE_DECKLINK
bool DeckLinkCompiled() { return false; }
std::vector<std::string> ListDeckLinkCards() { return {}; }
std::unique_ptr<CaptureSource> OpenDeckLink(const DeckLinkOptions& options) {
  options.Validate();
  throw Error(
      "decklink: this build has no DeckLink support (put the SDK headers in third_party/decklink/include "
      "or pass -DSERDP_DECKLINK_SDK_DIR, then rebuild)");
}
#endif

}  // namespace serdp::blackmagic
