#pragma once
// Umbrella header of the bmsdi library (Blackmagic SDI Camera Control Protocol).
#include "bmsdi/error.h"       // IWYU pragma: export
#include "bmsdi/parameters.h"  // IWYU pragma: export
#include "bmsdi/protocol.h"    // IWYU pragma: export
#include "bmsdi/text.h"        // IWYU pragma: export
#include "bmsdi/vanc.h"        // IWYU pragma: export
#include "bmsdi/video_mode.h"  // IWYU pragma: export
