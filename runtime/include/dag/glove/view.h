// The hand drawn from the glove: the hand model (models/hand) evaluated at a
// sample and a calibration, rendered by dag::Renderer, with a panel of the
// joint angles -- glove-view's picture, as in the paper's Figure 6.
#ifndef DAG_GLOVE_VIEW_H_
#define DAG_GLOVE_VIEW_H_

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include <memory>

#include "dag/camera.h"
#include "dag/glove/calibration.h"
#include "dag/mesh.h"
#include "dag/model.h"
#include "dag/render.h"

namespace dag {
namespace glove {

struct ViewOptions {
  int width = 560;   // of the hand's part of the picture
  int height = 560;
  double yaw_deg = 200.0;  // the camera about the model's y axis (dag::FramingCamera)
  double pitch_deg = -25.0;
  bool panel = true;       // the joint angles beside the hand
  std::string title;       // drawn in the top left corner
};

class HandView {
 public:
  // The camera frames the hand as the model's defaults (the flat hand) put it,
  // with room for the poses the hand can take, and stays there. Throws
  // std::invalid_argument when `hand` is not a glove hand model.
  HandView(const Model& hand, Calibration calibration, ViewOptions options);

  void set_calibration(const Calibration& calibration);
  const Calibration& calibration() const { return calibration_; }

  // A sample in the glove's record order: evaluates the model (positions only).
  void SetRecord(const std::vector<uint8_t>& record);
  // The joint angles (radians, sensor order) of the last record.
  const std::array<double, kSensors>& angles() const { return angles_; }
  const std::vector<uint8_t>& record() const { return record_; }

  // The panel's text: a heading, then each sensor's joint angle in degrees
  // ("index_mcp               45.0"), in sensor order.
  std::vector<std::string> PanelLines() const;
  // The sensor whose line the panel marks (glove-view's trackbars show it), -1
  // for none; a line drawn under the hand (the trackbars' caption), "" for none.
  void set_selected_sensor(int sensor) { selected_ = sensor; }
  void set_caption(std::string caption) { caption_ = std::move(caption); }

  // Draws the hand as the last SetRecord left it; the picture is valid until
  // the next call.
  const cv::Mat& Draw();

 private:
  const Model& hand_;
  HandParams params_;
  Calibration calibration_;
  ViewOptions options_;
  PinholeCamera camera_;
  std::unique_ptr<Renderer> renderer_;  // reused: its buffers are the picture's size
  Mesh mesh_;
  std::vector<double> q_;
  std::vector<double> positions_;
  std::vector<uint8_t> record_;
  std::array<double, kSensors> angles_{};
  int selected_ = -1;
  std::string caption_;
  cv::Mat picture_;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_VIEW_H_
