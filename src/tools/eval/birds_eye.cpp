#include "tools/eval/birds_eye.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "tools/eval/errors.hpp"
#include "hfsd/free_space_detector.hpp"

namespace hfsd {
namespace eval {
namespace {

// Drawing priority: a pixel shows the most important category of the points on it.
enum Category : std::uint8_t { kNone = 0, kUnscoredCat, kTn, kTerrainOk, kTp, kFn, kFp, kCategories };

const cv::Vec3b& colourOf(std::uint8_t c) {
  static const cv::Vec3b table[kCategories] = {colours::kBackground,   colours::kUnscored,     colours::kTrueNegative,
                                               colours::kTerrainRight, colours::kTruePositive, colours::kFalseNegative,
                                               colours::kFalsePositive};
  return table[c];
}

}  // namespace

const char* birdsEyeLegend() {
  return "green = ground predicted ground (TP), olive = predicted terrain (label 3) and right (TP in "
         "benchmark, TN in hfsd), magenta = non-ground predicted ground (FP), "
         "blue = ground missed (FN), light grey = non-ground predicted non-ground (TN), "
         "dark grey = not scored, black = no point; errors are drawn over correct points; "
         "x forward = up, y left = left, white cross = sensor";
}

cv::Mat renderBirdsEye(const hfsd::CloudView& cloud, const Eigen::Isometry3f& T,
                       const std::vector<std::uint8_t>& predicted, const std::vector<std::uint32_t>& raw_labels,
                       Protocol protocol, const BirdsEyeOptions& opt) {
  if (predicted.size() != cloud.size() || raw_labels.size() != cloud.size()) {
    std::ostringstream s;
    s << "bird's-eye view: cloud has " << cloud.size() << " points, prediction " << predicted.size() << ", labels "
      << raw_labels.size();
    throw EvalError(s.str());
  }
  const int n = opt.size_px;
  cv::Mat cat(n, n, CV_8U, cv::Scalar(kNone));
  const Eigen::Vector3f sensor = T.translation();
  const float inv_res = 1.0F / opt.metres_per_px;
  const float centre = 0.5F * static_cast<float>(n);

  std::size_t i = 0;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    for (std::uint32_t c = 0; c < cloud.width; ++c, ++i) {
      const std::uint8_t* pt = cloud.point(r, c);
      const Eigen::Vector3f p(hfsd::readField(pt, cloud.x), hfsd::readField(pt, cloud.y), hfsd::readField(pt, cloud.z));
      if (!p.allFinite() || p.isZero(0.0F)) continue;  // no return
      const Eigen::Vector3f q = T * p - sensor;        // target-frame axes, sensor at the origin
      const int col = static_cast<int>(std::floor(centre - q.y() * inv_res));
      const int row = static_cast<int>(std::floor(centre - q.x() * inv_res));
      if (col < 0 || col >= n || row < 0 || row >= n) continue;
      const bool pred_ground = predictedGround(protocol, predicted[i]);
      std::uint8_t k = kUnscoredCat;
      switch (groundTruth(protocol, raw_labels[i])) {
        case Truth::Unscored: k = kUnscoredCat; break;
        case Truth::Ground: k = pred_ground ? kTp : kFn; break;
        case Truth::NonGround: k = pred_ground ? kFp : kTn; break;
      }
      // terrain predicted and right (TP in benchmark, TN in hfsd): its own colour
      if (predicted[i] == hfsd::kTerrain && (k == kTp || k == kTn)) k = kTerrainOk;
      std::uint8_t& cell = cat.at<std::uint8_t>(row, col);
      if (k > cell) cell = k;
    }
  }

  cv::Mat img(n, n, CV_8UC3);
  for (int r = 0; r < n; ++r) {
    const auto* k = cat.ptr<std::uint8_t>(r);
    auto* o = img.ptr<cv::Vec3b>(r);
    for (int c = 0; c < n; ++c) o[c] = colourOf(k[c]);
  }
  const cv::Point mid(n / 2, n / 2);
  cv::line(img, mid - cv::Point(6, 0), mid + cv::Point(6, 0), cv::Scalar(255, 255, 255), 1);
  cv::line(img, mid - cv::Point(0, 6), mid + cv::Point(0, 6), cv::Scalar(255, 255, 255), 1);

  // Legend.
  const struct {
    const char* text;
    cv::Vec3b colour;
  } legend[] = {{"TP ground", colours::kTruePositive},
                {"terrain (label 3), right", colours::kTerrainRight},
                {"FP (pred. ground)", colours::kFalsePositive},
                {"FN (missed ground)", colours::kFalseNegative},
                {"TN", colours::kTrueNegative},
                {"not scored", colours::kUnscored}};
  int y = 14;
  for (const auto& l : legend) {
    cv::rectangle(img, cv::Rect(8, y - 9, 10, 10), cv::Scalar(l.colour[0], l.colour[1], l.colour[2]), cv::FILLED);
    cv::putText(img, l.text, cv::Point(24, y), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(255, 255, 255), 1,
                cv::LINE_AA);
    y += 16;
  }
  std::ostringstream s;
  s << toString(protocol) << ", " << opt.metres_per_px << " m/px";
  cv::putText(img, s.str(), cv::Point(8, y), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return img;
}

cv::Mat renderGrid(const hfsd::FreeSpaceGrid& grid, const std::vector<hfsd::DropEdge>& edges, int px_per_cell) {
  const int k = std::max(1, px_per_cell);
  cv::Mat img(grid.height * k, grid.width * k, CV_8UC3, cv::Scalar(60, 60, 60));
  // Image row 0 is the grid's largest x (forward up), image column 0 its largest y (left left).
  const auto pixel = [&](float x, float y, int& u, int& v) {
    u = static_cast<int>((grid.origin.y() + static_cast<float>(grid.height) * grid.resolution - y) / grid.resolution *
                         static_cast<float>(k));
    v = static_cast<int>((grid.origin.x() + static_cast<float>(grid.width) * grid.resolution - x) / grid.resolution *
                         static_cast<float>(k));
    return u >= 0 && v >= 0 && u < img.cols && v < img.rows;
  };
  for (int iy = 0; iy < grid.height; ++iy) {
    for (int ix = 0; ix < grid.width; ++ix) {
      const std::int8_t c =
          grid.data[static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.width) + static_cast<std::size_t>(ix)];
      if (c == hfsd::kCellUnknown) continue;
      const cv::Scalar colour = c >= 50 ? cv::Scalar(0, 0, 0) : cv::Scalar(215, 215, 215);
      const int u = (grid.height - 1 - iy) * k, v = (grid.width - 1 - ix) * k;
      cv::rectangle(img, cv::Rect(u, v, k, k), colour, cv::FILLED);
    }
  }
  for (const hfsd::DropEdge& e : edges) {
    int u = 0, v = 0;
    if (pixel(e.point.x(), e.point.y(), u, v)) cv::circle(img, cv::Point(u, v), 1, cv::Scalar(0, 0, 255), cv::FILLED);
  }
  int u = 0, v = 0;
  const Eigen::Vector2f centre = grid.origin + 0.5F * grid.resolution * Eigen::Vector2f(grid.width, grid.height);
  if (pixel(centre.x(), centre.y(), u, v)) {
    cv::line(img, cv::Point(u - 6, v), cv::Point(u + 6, v), cv::Scalar(255, 255, 255), 1);
    cv::line(img, cv::Point(u, v - 6), cv::Point(u, v + 6), cv::Scalar(255, 255, 255), 1);
  }
  const char* legend[] = {"free: light grey", "unknown: dark grey", "occupied: black", "drop edges: red"};
  for (int i = 0; i < 4; ++i) {
    cv::putText(img, legend[i], cv::Point(8, 18 + 16 * i), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                i == 3 ? cv::Scalar(0, 0, 255) : cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  return img;
}

}  // namespace eval
}  // namespace hfsd
