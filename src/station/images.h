#pragma once
// JPEGs for the pages (preview.cpp): the recorder's live previews and the player's frames.
#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <memory>
#include <string>

namespace serdp::station {

// 8-bit BGR at most `width` pixels wide (16-bit scaled, grey / BGRA converted); empty if the
// frame's depth is not 8 or 16 bit.
cv::Mat PreviewImage(const cv::Mat& frame, int width);
// JPEG bytes, prefixed by the kind byte when kind >= 0 (the WebSocket's binary messages);
// nullptr if the image is empty or does not encode.
std::shared_ptr<const std::string> EncodeJpeg(int kind, const cv::Mat& bgr, int quality);

}  // namespace serdp::station
