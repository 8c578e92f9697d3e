#pragma once
// OpenCV FileStorage throws cv::Exception when a node has the wrong type (a map where a
// matrix is expected, text for a number), and its parser std::length_error on some damaged
// text (both found by fuzzing, tests/fuzz/regressions/calibration). Readers of user files turn that into one clean
// FormatError naming the file, never raw OpenCV text or an exception of another kind.
#include <opencv2/core.hpp>

#include <exception>
#include <filesystem>
#include <string>

#include "core/error.h"

namespace serdp::detail {

template <typename F>
auto CvRead(const std::filesystem::path& path, F&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const Error&) {
    throw;
  } catch (const std::exception&) {  // cv::Exception, and std::length_error from the YAML parser
    throw FormatError(path.string() + ": malformed OpenCV YAML (a value has the wrong type or shape)");
  }
}

// `node >> mat` for the small matrices of a calibration file: an !!opencv-matrix whose rows x
// cols exceed max_elements is refused before OpenCV allocates it (a damaged file declared
// 16 GB; tests/fuzz/regressions/calibration).
inline void ReadSmallMat(const cv::FileNode& node, cv::Mat& m, size_t max_elements, const std::filesystem::path& path,
                         const char* name) {
  if (node.isMap()) {
    const cv::FileNode r = node["rows"], c = node["cols"];
    const bool ints = r.isInt() && c.isInt();
    const double rows = ints ? static_cast<double>(static_cast<int>(r)) : -1;
    const double cols = ints ? static_cast<double>(static_cast<int>(c)) : -1;
    if (!(rows >= 0 && cols >= 0 && rows * cols <= static_cast<double>(max_elements)))
      throw FormatError(path.string() + ": '" + name + "' is not a matrix of at most " + std::to_string(max_elements) +
                        " elements (rows and cols must be small integers)");
  }
  node >> m;
}

}  // namespace serdp::detail
