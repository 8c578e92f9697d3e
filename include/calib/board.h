#pragma once
// Chessboard target description and detection (OpenCV corners refined to sub-pixel).
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace serdp {
class YamlWriter;
}

namespace serdp::calib {

// A chessboard counted by its inner corners (OpenCV's pattern size), square side in metres.
struct ChessboardSpec {
  int cols = 9;           // inner corners along a row (pattern width)
  int rows = 6;           // inner corners along a column (pattern height)
  double square = 0.025;  // metres

  int NumCorners() const { return cols * rows; }
  // Throws InvalidArgument unless cols, rows >= 2 and square > 0.
  void Validate() const;
};

// Parses "9x6" (inner corners, cols x rows). Throws InvalidArgument on anything else.
ChessboardSpec ParseBoardSize(const std::string& text, double square);

// Board corners in the target frame: row-major as OpenCV returns them, z = 0,
// corner (i, j) at (i * square, j * square, 0). The target origin is corner 0.
std::vector<cv::Point3f> BoardObjectPoints(const ChessboardSpec& board);

struct DetectOptions {
  int subpix_window = 11;   // half size of the cornerSubPix window is window/2 (px)
  bool fast_check = false;  // CALIB_CB_FAST_CHECK: quicker rejection of boardless images
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

// Finds the inner corners in an 8-bit grey or BGR image. Returns false when the full
// board is not found; on success `corners` holds NumCorners() sub-pixel points.
bool DetectChessboard(const cv::Mat& image, const ChessboardSpec& board, std::vector<cv::Point2f>* corners,
                      const DetectOptions& options = {});

}  // namespace serdp::calib
