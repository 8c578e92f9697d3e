#pragma once
// Portable Float Map, grey variant: "Pf\n<w> <h>\n<scale>\n" then float32 rows stored bottom
// to top; a negative scale means little-endian. We write scale -1 and +inf for "no match"
// (as Middlebury's ground truth does); the reader accepts both endiannesses.
#include <opencv2/core.hpp>

#include <filesystem>

namespace serdp::lsdslam::stereo {

// img: CV_32FC1, row 0 = top. NaN is written as +inf. Throws IoError.
void WritePfm(const std::filesystem::path& path, const cv::Mat& img);
// Returns CV_32FC1 with row 0 = top. Throws IoError / FormatError (colour "PF" is rejected).
cv::Mat ReadPfm(const std::filesystem::path& path);

}  // namespace serdp::lsdslam::stereo
