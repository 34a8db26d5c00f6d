// The comparison refinement CornerRefinement::corner_subpix: cv::cornerSubPix on the colour score
// around the visible corners of the opening's polygon.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "racetick/core/gate.hpp"
#include "racetick/perception/gate_color.hpp"

namespace racetick::detail {

class CornerSubpix {
 public:
  /// Refines the visible corners px (full-resolution px) on the score of region roi of src (BGR8);
  /// leaves them as they are when one lies too close to the region's border for the window.
  void refine(const cv::Mat& src, const cv::Rect& roi, const GateColor& color,
              std::array<Eigen::Vector2d, corner_count>& px, const std::array<bool, corner_count>& vis) {
    if (score_buf_.rows < src.rows || score_buf_.cols < src.cols)
      score_buf_.create(src.rows, src.cols, CV_8UC1);
    cv::Mat score = score_buf_(cv::Rect(0, 0, roi.width, roi.height));
    const cv::Mat in = src(roi);
    for (int y = 0; y < roi.height; ++y) {
      const std::uint8_t* p = in.ptr<std::uint8_t>(y);
      std::uint8_t* q = score.ptr<std::uint8_t>(y);
      for (int x = 0; x < roi.width; ++x) {
        q[x] =
            cv::saturate_cast<std::uint8_t>(255.0 * gate_score(p[3 * x], p[3 * x + 1], p[3 * x + 2], color));
      }
    }
    pts_.clear();
    for (std::size_t k = 0; k < 4; ++k) {
      if (vis[k])
        pts_.emplace_back(static_cast<float>(px[k].x() - roi.x), static_cast<float>(px[k].y() - roi.y));
    }
    const int win = std::clamp(static_cast<int>(0.08 * std::min(roi.width, roi.height)), 2, 5);
    bool inside = true;
    for (const cv::Point2f& p : pts_) {
      const double x = p.x, y = p.y;
      inside = inside && x > win + 1 && y > win + 1 && x < roi.width - win - 2 && y < roi.height - win - 2;
    }
    if (!inside || pts_.empty()) return;
    cv::cornerSubPix(score, pts_, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 20, 0.01));
    std::size_t j = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      if (!vis[k]) continue;
      px[k] = Eigen::Vector2d(static_cast<double>(pts_[j].x) + roi.x, static_cast<double>(pts_[j].y) + roi.y);
      ++j;
    }
  }

 private:
  cv::Mat score_buf_;
  std::vector<cv::Point2f> pts_;
};

}  // namespace racetick::detail
