// A pinhole camera (OpenCV convention: x right, y down, z forward) with the
// projection's Jacobian, for drawing models and for the 2-D residuals of
// tracking.
#ifndef DAG_CAMERA_H_
#define DAG_CAMERA_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace dag {

// Points at or closer than this depth (camera z) are not projectable: their
// projection would be infinite or mirrored.
inline constexpr double kMinProjectionDepth = 1e-9;

class PinholeCamera {
 public:
  // A 640x480 camera with a 60 degree vertical field of view at the world
  // origin.
  PinholeCamera();
  // Intrinsics in pixels; the pose is the identity. Throws
  // std::invalid_argument for non-positive or non-finite focal lengths or image
  // sizes.
  PinholeCamera(double fx, double fy, double cx, double cy, int width,
                int height);
  // Square pixels, principal point at the image centre.
  static PinholeCamera FromFieldOfView(int width, int height,
                                       double vertical_fov_deg);

  // World-to-camera pose: x_camera = R x_world + t. Throws
  // std::invalid_argument when R is not a rotation (to 1e-6) or anything is
  // non-finite.
  void SetPose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);
  // Places the camera at `eye` looking at `target`, `up` pointing up in the
  // image. Throws std::invalid_argument when eye == target or up is parallel to
  // the view.
  void LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
              const Eigen::Vector3d& up);

  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const Eigen::Matrix3d& rotation() const { return R_; }
  const Eigen::Vector3d& translation() const { return t_; }
  // The camera centre in world coordinates.
  Eigen::Vector3d Center() const { return -R_.transpose() * t_; }

  Eigen::Vector3d ToCamera(const Eigen::Vector3d& world) const {
    return R_ * world + t_;
  }

  // Pixel of a camera-frame point and, when `jacobian` is given, d pixel / d
  // point (2x3). Returns false, leaving the outputs untouched, for a point that
  // is not projectable (z <= kMinProjectionDepth, or not finite).
  bool ProjectCameraPoint(
      const Eigen::Vector3d& point, Eigen::Vector2d* pixel,
      Eigen::Matrix<double, 2, 3>* jacobian = nullptr) const;
  // The same for a world point; the Jacobian is with respect to the world
  // point.
  bool Project(const Eigen::Vector3d& world, Eigen::Vector2d* pixel,
               Eigen::Matrix<double, 2, 3>* jacobian = nullptr) const;
  // The world point at camera depth `depth` that projects to `pixel`.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel, double depth) const;
  // Inside the image: pixel centres are at integer coordinates, so the image
  // spans
  // [-0.5, width - 0.5) x [-0.5, height - 0.5).
  bool InImage(const Eigen::Vector2d& pixel) const;

 private:
  double fx_, fy_, cx_, cy_;
  int width_, height_;
  Eigen::Matrix3d R_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_ = Eigen::Vector3d::Zero();
};

// A camera of the given image size that frames all finite `points`: it looks at
// the centre of their bounding box from far enough for their bounding sphere to
// fit the view. yaw_deg turns the camera about the world y axis and pitch_deg
// raises it, from a default view from +z (towards -z, y up) -- the frame of the
// face model, whose z axis points out of the face towards the viewer.
PinholeCamera FramingCamera(const std::vector<Eigen::Vector3d>& points,
                            int width, int height, double yaw_deg = 0.0,
                            double pitch_deg = 0.0,
                            double vertical_fov_deg = 30.0);

// The rotation of the quaternion (w, x, y, z), normalised first. Throws
// std::invalid_argument for a zero or non-finite quaternion (no rotation).
Eigen::Matrix3d RotationFromQuaternion(double w, double x, double y, double z);

}  // namespace dag

#endif  // DAG_CAMERA_H_
