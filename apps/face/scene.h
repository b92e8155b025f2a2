// What face-synth and face-tracker share: the camera convention, the six
// landmarks of the output, and the JSON-lines record of one frame
// (../shared/design/interfaces.md, face-tracker).
#ifndef DAG_APPS_FACE_SCENE_H_
#define DAG_APPS_FACE_SCENE_H_

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dag/camera.h"
#include "dag/model.h"

namespace dag::face {

// The landmarks every output line carries, subject's right and left.
inline constexpr std::array<const char*, 6> kTrackedLandmarks = {
    "nose_tip", "right_eye_outer", "left_eye_outer",
    "mouth_right", "mouth_left", "chin"};

// The face model's nostrils: the middles of its dark openings seen from the
// front, either side of the midline below the nose tip (mm, the mask's frame,
// at the neutral shape). face-synth paints them there; face-tracker's
// acquisition finds them for the length of the nose. (They belong in
// models/face as points of the mask, beside its landmarks.)
inline constexpr double kNostrilX = 7.5;
inline constexpr double kNostrilBelowTip = 9.0;

// The vertical field of view assumed for a video whose camera is unknown. With
// a face far from the camera compared with its depth the exact value matters
// little: depth and focal length trade off.
inline constexpr double kDefaultFovDeg = 30.0;

// The camera of a video frame: at the world origin, looking along world -z with
// world y up, so that the face model (z out of the face, y up) at the identity
// rotation and a translation (0, 0, -d) faces the camera.
PinholeCamera VideoCamera(int width, int height,
                          double vertical_fov_deg = kDefaultFovDeg);

// The same camera seeing only the pixels of `roi` (x, y, w, h): its image is
// that window, so z-buffers and visibility cost the window's size only.
PinholeCamera CropCamera(const PinholeCamera& camera, int x, int y, int width,
                         int height);

// The pose quaternion (w, x, y, z) of R = Rz(roll) Ry(yaw) Rx(pitch), angles in
// radians about the world axes (y up, z towards the camera): yaw turns the face
// towards the image's right, pitch lifts the chin... towards the camera (+x
// rotation), roll turns it counter-clockwise in the image's frame... as seen
// by the right-handed world.
std::array<double, 4> QuaternionFromAngles(double yaw, double pitch,
                                           double roll);

// One line of the output.
struct FrameRecord {
  int frame = 0;
  bool tracking = false;
  std::vector<std::pair<std::string, double>> params;  // model order
  std::vector<std::pair<std::string, Eigen::Vector2d>> landmarks;
  std::optional<std::array<double, 4>> face_box;  // x, y, w, h

  // The landmark of that name, or nullptr.
  const Eigen::Vector2d* Landmark(const std::string& name) const;
  // The parameter of that name; NaN when absent.
  double Param(const std::string& name) const;
};

// One JSON object on one line (no newline at the end).
std::string ToJsonLine(const FrameRecord& record);
// The reverse; throws std::runtime_error naming what is wrong.
FrameRecord ParseJsonLine(const std::string& line);
// All records of a JSON-lines file; throws std::runtime_error "path:line: ...".
std::vector<FrameRecord> ReadJsonLines(const std::string& path);

// The landmark nodes of kTrackedLandmarks in `model`; throws
// std::invalid_argument when the model lacks one.
std::vector<int> TrackedLandmarkNodes(const Model& model);

// Pixels of `nodes` (positions: 3 per node of the whole model). Unprojectable
// nodes give NaN.
std::vector<Eigen::Vector2d> ProjectNodes(const PinholeCamera& camera,
                                          const double* positions,
                                          const std::vector<int>& nodes);

// Fills params, landmarks and face_box of `record` from the model's positions
// (all nodes) at q: the box bounds every node that projects.
void DescribeFace(const Model& model, const PinholeCamera& camera,
                  const std::vector<double>& q, const double* positions,
                  FrameRecord* record);

}  // namespace dag::face

#endif  // DAG_APPS_FACE_SCENE_H_
