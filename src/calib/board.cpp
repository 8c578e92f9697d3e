#include "calib/board.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <regex>

#include "core/error.h"
#include "core/yaml.h"

namespace serdp::calib {

void ChessboardSpec::Validate() const {
  SERDP_CHECK_ARG(cols >= 2 && rows >= 2, "chessboard needs at least 2x2 inner corners, got ", cols, "x", rows);
  SERDP_CHECK_ARG(square > 0, "chessboard square size must be positive (metres), got ", square);
}

ChessboardSpec ParseBoardSize(const std::string& text, double square) {
  static const std::regex re(R"(^\s*(\d+)\s*[xX]\s*(\d+)\s*$)");
  std::smatch m;
  SERDP_CHECK_ARG(std::regex_match(text, m, re), "board size must look like 9x6 (inner corners), got '", text, "'");
  ChessboardSpec b;
  b.cols = std::stoi(m[1].str());
  b.rows = std::stoi(m[2].str());
  b.square = square;
  b.Validate();
  return b;
}

std::vector<cv::Point3f> BoardObjectPoints(const ChessboardSpec& board) {
  std::vector<cv::Point3f> pts;
  pts.reserve(static_cast<size_t>(board.NumCorners()));
  for (int j = 0; j < board.rows; ++j)
    for (int i = 0; i < board.cols; ++i)
      pts.emplace_back(static_cast<float>(i * board.square), static_cast<float>(j * board.square), 0.f);
  return pts;
}

void DetectOptions::Validate() const {
  SERDP_CHECK_ARG(subpix_window >= 3, "subpix_window must be >= 3 px, got ", subpix_window);
}

void DetectOptions::Describe(YamlWriter& y) const {
  y.Field("subpix_window", subpix_window);
  y.Field("fast_check", fast_check);
}

bool DetectChessboard(const cv::Mat& image, const ChessboardSpec& board, std::vector<cv::Point2f>* corners,
                      const DetectOptions& options) {
  board.Validate();
  options.Validate();
  SERDP_CHECK_ARG(!image.empty(), "DetectChessboard: empty image");
  SERDP_CHECK_ARG(image.depth() == CV_8U, "DetectChessboard: expected an 8-bit image");
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4)
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  else
    gray = image;
  int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
  if (options.fast_check) flags |= cv::CALIB_CB_FAST_CHECK;
  corners->clear();
  if (!cv::findChessboardCorners(gray, cv::Size(board.cols, board.rows), *corners, flags)) return false;
  const int half = options.subpix_window / 2;
  cv::cornerSubPix(gray, *corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  return static_cast<int>(corners->size()) == board.NumCorners();
}

}  // namespace serdp::calib
