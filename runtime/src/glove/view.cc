#include "dag/glove/view.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

namespace dag {
namespace glove {
namespace {

constexpr double kDegree = M_PI / 180.0;
const cv::Vec3b kBackground(48, 40, 36);
const cv::Vec3b kSkin(150, 180, 215);
const cv::Scalar kText(225, 225, 225);
const cv::Scalar kDim(150, 150, 150);
const cv::Scalar kHighlight(120, 220, 255);
constexpr int kPanelWidth = 230;

}  // namespace

HandView::HandView(const Model& hand, Calibration calibration, ViewOptions options)
    : hand_(hand),
      params_(hand),
      calibration_(calibration),
      options_(options),
      q_(hand.DefaultParams()),
      positions_(3 * hand.num_nodes()) {
  // Frame the flat hand: its bounding sphere holds every pose of the digits.
  params_.SetCalibration(calibration_, &q_);
  hand_.Evaluate(hand.DefaultParams().data(), positions_.data(), nullptr);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < hand.num_nodes(); ++i) {
    points.emplace_back(positions_[3 * i], positions_[3 * i + 1], positions_[3 * i + 2]);
  }
  camera_ = FramingCamera(points, options_.width, options_.height, options_.yaw_deg,
                          options_.pitch_deg);
  renderer_ = std::make_unique<Renderer>(camera_, kBackground);
  mesh_ = MeshFromPositions(hand_, positions_.data());
  record_.assign(GloveSensors(calibration_.sensors).size(), 0);
  for (size_t i = 0; i < record_.size(); ++i) {
    record_[i] = static_cast<uint8_t>(
        std::clamp(std::lround(calibration_.offset[GloveSensors(calibration_.sensors)[i]]),
                   1L, 254L));
  }
  SetRecord(record_);
}

void HandView::set_calibration(const Calibration& calibration) {
  calibration_ = calibration;
  params_.SetCalibration(calibration_, &q_);
  SetRecord(record_);
}

void HandView::SetRecord(const std::vector<uint8_t>& record) {
  params_.SetRecord(record, calibration_, &q_);
  record_ = record;
  std::array<double, kSensors> raw = calibration_.offset;
  const std::vector<int> order = GloveSensors(calibration_.sensors);
  for (size_t i = 0; i < order.size(); ++i) raw[order[i]] = record[i];
  angles_ = calibration_.JointAngles(raw);
  hand_.Evaluate(q_.data(), positions_.data(), nullptr);
}

std::vector<std::string> HandView::PanelLines() const {
  std::vector<std::string> lines = {"joint angles (deg)"};
  for (int k = 0; k < kSensors; ++k) {
    char text[64];
    std::snprintf(text, sizeof(text), "%-22s %6.1f", SensorNames()[k], angles_[k] / kDegree);
    lines.push_back(text);
  }
  return lines;
}

const cv::Mat& HandView::Draw() {
  for (int i = 0; i < hand_.num_nodes(); ++i) {
    mesh_.vertices[i] = Eigen::Vector3d(positions_[3 * i], positions_[3 * i + 1],
                                        positions_[3 * i + 2]);
  }
  Renderer& renderer = *renderer_;
  renderer.Clear(kBackground);
  RenderOptions shading;
  shading.shading = Shading::kGouraud;
  shading.color = kSkin;
  // Every piece of the hand is a closed, outward-facing surface: what faces
  // away is hidden anyway.
  shading.cull_back_faces = true;
  renderer.DrawMesh(mesh_, shading);
  const int panel = options_.panel ? kPanelWidth : 0;
  picture_.create(options_.height, options_.width + panel, CV_8UC3);
  picture_.setTo(cv::Scalar(kBackground[0], kBackground[1], kBackground[2]));
  renderer.image().copyTo(picture_(cv::Rect(0, 0, options_.width, options_.height)));
  // The title and the caption on the hand's part alone: a long one is cut
  // there rather than written over the panel.
  cv::Mat hand_part = picture_(cv::Rect(0, 0, options_.width, options_.height));
  if (!options_.title.empty()) {
    cv::putText(hand_part, options_.title, cv::Point(10, 22), cv::FONT_HERSHEY_SIMPLEX,
                0.55, kText, 1, cv::LINE_AA);
  }
  if (!caption_.empty()) {
    cv::putText(hand_part, caption_, cv::Point(10, options_.height - 12),
                cv::FONT_HERSHEY_PLAIN, 1.0, kHighlight, 1, cv::LINE_AA);
  }
  if (panel > 0) {
    const int x = options_.width + 8;
    int y = 22;
    const std::vector<std::string> lines = PanelLines();
    cv::putText(picture_, lines[0], cv::Point(x, y), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                kText, 1, cv::LINE_AA);
    y += 8;
    const int line = std::max(14, (options_.height - 40) / kSensors);
    const std::vector<int> order = GloveSensors(calibration_.sensors);
    for (int k = 0; k < kSensors; ++k) {
      y += line;
      const bool has_sensor = std::find(order.begin(), order.end(), k) != order.end();
      if (k == selected_) {
        cv::rectangle(picture_, cv::Rect(x - 4, y - line + 3, panel - 8, line),
                      cv::Scalar(90, 70, 60), cv::FILLED);
      }
      cv::putText(picture_, lines[1 + k], cv::Point(x, y), cv::FONT_HERSHEY_PLAIN, 0.85,
                  k == selected_ ? kHighlight : has_sensor ? kText : kDim, 1,
                  cv::LINE_AA);
    }
  }
  return picture_;
}

}  // namespace glove
}  // namespace dag
