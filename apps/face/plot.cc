#include "plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace dag::face {

cv::Mat PlotParams(const Model& model, const std::vector<FrameRecord>& records) {
  const int panel_h = 64, left = 130, right = 20, top = 28, width = 1000;
  const int n = model.num_params();
  cv::Mat image(top + n * panel_h + 30, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int frames = records.empty() ? 1 : records.back().frame + 1;
  auto fx = [&](double f) { return left + (width - left - right) * f / std::max(1, frames - 1); };
  cv::putText(image, "parameters per frame (grey: lost)", cv::Point(left, 18),
              cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  for (int p = 0; p < n; ++p) {
    const ParamInfo& info = model.param(p);
    const int y0 = top + p * panel_h, y1 = y0 + panel_h - 8;
    for (const FrameRecord& r : records) {
      if (r.tracking) continue;
      const int xa = static_cast<int>(fx(r.frame - 0.5)), xb = static_cast<int>(fx(r.frame + 0.5));
      cv::rectangle(image, cv::Point(xa, y0), cv::Point(std::max(xb, xa + 1), y1),
                    cv::Scalar(215, 215, 215), cv::FILLED);
    }
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    for (const FrameRecord& r : records) {
      const double v = r.Param(info.name);
      if (r.tracking && std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    if (!(hi >= lo)) lo = info.default_value - 1, hi = info.default_value + 1;
    // The declared range when the values use a good part of it (expressions),
    // else the values' own range (pose: a quaternion moves little in [-1, 1]).
    if (info.has_lower() && info.has_upper() && hi - lo > 0.3 * (info.upper - info.lower)) {
      lo = std::min(lo, info.lower);
      hi = std::max(hi, info.upper);
    } else {
      const double pad = 0.1 * std::max(hi - lo, 1e-3);
      lo -= pad;
      hi += pad;
    }
    auto fy = [&](double v) { return y1 - (y1 - y0) * (v - lo) / (hi - lo); };
    cv::rectangle(image, cv::Point(left, y0), cv::Point(width - right, y1), cv::Scalar(150, 150, 150), 1);
    cv::putText(image, info.name, cv::Point(6, y0 + 24), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    char range[64];
    std::snprintf(range, sizeof range, "%.3g .. %.3g", lo, hi);
    cv::putText(image, range, cv::Point(6, y0 + 42), cv::FONT_HERSHEY_SIMPLEX, 0.35,
                cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
    bool have = false;
    cv::Point last;
    for (const FrameRecord& r : records) {
      const double v = r.Param(info.name);
      if (!r.tracking || !std::isfinite(v)) {
        have = false;
        continue;
      }
      const cv::Point pt(static_cast<int>(fx(r.frame)), static_cast<int>(fy(v)));
      if (have) cv::line(image, last, pt, cv::Scalar(180, 90, 20), 1, cv::LINE_AA);
      last = pt;
      have = true;
    }
  }
  for (int f = 0; f < frames; f += std::max(1, frames / 10 / 10 * 10)) {
    const int x = static_cast<int>(fx(f));
    cv::putText(image, std::to_string(f), cv::Point(x - 8, top + n * panel_h + 14),
                cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  return image;
}

}  // namespace dag::face
