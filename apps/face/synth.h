// face-synth's renderer: the face model with a painted skin texture (brows,
// lids, lips, nostrils and freckle-like blotches that optical flow can hold on
// to) along a known trajectory of pose, expressions and a non-default static
// shape, with changing light and sensor noise. The truth of every frame is a
// FrameRecord in the tracker's own schema.
#ifndef DAG_APPS_FACE_SYNTH_H_
#define DAG_APPS_FACE_SYNTH_H_

#include <cstdint>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "dag/camera.h"
#include "dag/mesh.h"
#include "dag/model.h"
#include "scene.h"

namespace dag::face {

struct SynthOptions {
  int width = 640;
  int height = 480;
  int frames = 120;
  double fps = 30.0;
  double fov_deg = kDefaultFovDeg;
  double distance = 650.0;   // mm from the camera to the face at rest
  double motion = 1.0;       // scales the trajectory's amplitudes
  double noise_sigma = 2.0;  // grey levels, per pixel and frame
  unsigned seed = 1;
  // The noise's own stream, drawn frame after frame in the order rendered; 0 is
  // OpenCV's default state (what face-synth draws).
  uint64_t noise_seed = 0;
  // Frame ranges [first, last) in which something covers the face, or in which
  // the face moves out of the picture and back.
  std::vector<std::pair<int, int>> occlusions;
  std::vector<std::pair<int, int>> exits;
  // A hard cut to another person at this frame (-1: none): other shape, other
  // texture, other place.
  int cut = -1;
};

class FaceSynth {
 public:
  // The model must be the face model (its six tracked landmarks, brows and
  // lips); it must outlive this object.
  FaceSynth(const Model& model, SynthOptions options);

  const PinholeCamera& camera() const { return camera_; }
  const SynthOptions& options() const { return options_; }

  // The true parameters at a frame.
  std::vector<double> Params(int frame) const;
  // Renders a frame; `truth` gets the frame's record: "tracking" while the
  // face is in the picture and not covered, "lost" otherwise (its landmarks
  // are still given where they project).
  cv::Mat Render(int frame, FrameRecord* truth);

 private:
  int Person(int frame) const { return options_.cut >= 0 && frame >= options_.cut; }

  const Model& model_;
  SynthOptions options_;
  PinholeCamera camera_;
  std::vector<Eigen::Vector2d> uvs_;
  cv::Mat textures_[2];
  cv::Mat background_;
  cv::RNG noise_rng_;
};

}  // namespace dag::face

#endif  // DAG_APPS_FACE_SYNTH_H_
