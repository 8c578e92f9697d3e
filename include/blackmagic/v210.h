#pragma once
// v210: 10-bit 4:2:2 YCbCr as DeckLink cards deliver it (bmdFormat10BitYUV). Little-endian
// 32-bit words holding three 10-bit fields (bits 0-9, 10-19, 20-29); every 4 words carry 6
// pixels: w0 = Cb0 Y0 Cr0, w1 = Y1 Cb1 Y2, w2 = Cr1 Y3 Cb2, w3 = Y4 Cr2 Y5. Rows are padded
// to 128-byte blocks of 48 pixels.
#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace serdp::blackmagic {

// Bytes per v210 row for `width` pixels: ((width + 47) / 48) * 128.
size_t V210RowBytes(int width);

// v210 -> CV_16UC2, 10-bit code values 0..1023 kept exact: channel 0 = Y, channel 1 = Cb
// on even and Cr on odd columns (the YUYV arrangement). width must be even.
cv::Mat UnpackV210(const void* data, int width, int height, size_t row_bytes);

// The inverse of UnpackV210 (values above 1023 are clamped); padding bytes are zero.
std::vector<uint8_t> PackV210(const cv::Mat& ycbcr422);

// 10-bit 4:2:2 (as from UnpackV210) -> CV_16UC3 BGR, BT.709 video range (Y 64..940,
// C 64..960) scaled to 0..65535. Keeps more than 8 bits per channel for the encoder.
cv::Mat YCbCr422ToBgr16(const cv::Mat& ycbcr422);

}  // namespace serdp::blackmagic
