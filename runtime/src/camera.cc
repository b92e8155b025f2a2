#include "dag/camera.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dag {

PinholeCamera::PinholeCamera()
    : PinholeCamera(FromFieldOfView(640, 480, 60.0)) {}

PinholeCamera::PinholeCamera(double fx, double fy, double cx, double cy,
                             int width, int height)
    : fx_(fx), fy_(fy), cx_(cx), cy_(cy), width_(width), height_(height) {
  if (!(fx > 0.0) || !(fy > 0.0) || !std::isfinite(fx) || !std::isfinite(fy) ||
      !std::isfinite(cx) || !std::isfinite(cy)) {
    throw std::invalid_argument(
        "PinholeCamera: focal lengths must be positive and finite");
  }
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument(
        "PinholeCamera: the image size must be positive");
  }
}

PinholeCamera PinholeCamera::FromFieldOfView(int width, int height,
                                             double vertical_fov_deg) {
  if (!(vertical_fov_deg > 0.0 && vertical_fov_deg < 180.0)) {
    throw std::invalid_argument(
        "PinholeCamera: the field of view must be in (0, 180) degrees");
  }
  const double f =
      0.5 * height / std::tan(0.5 * vertical_fov_deg * M_PI / 180.0);
  return PinholeCamera(f, f, 0.5 * (width - 1), 0.5 * (height - 1), width,
                       height);
}

void PinholeCamera::SetPose(const Eigen::Matrix3d& R,
                            const Eigen::Vector3d& t) {
  if (!R.allFinite() || !t.allFinite()) {
    throw std::invalid_argument(
        "PinholeCamera::SetPose: the pose is not finite");
  }
  if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) ||
      R.determinant() < 0) {
    throw std::invalid_argument("PinholeCamera::SetPose: R is not a rotation");
  }
  R_ = R;
  t_ = t;
}

void PinholeCamera::LookAt(const Eigen::Vector3d& eye,
                           const Eigen::Vector3d& target,
                           const Eigen::Vector3d& up) {
  const Eigen::Vector3d forward = target - eye;
  if (!(forward.norm() > 0.0) || !forward.allFinite() || !up.allFinite()) {
    throw std::invalid_argument(
        "PinholeCamera::LookAt: eye and target must differ");
  }
  const Eigen::Vector3d z = forward.normalized();
  // Image y points down, so the camera's y axis is -up made orthogonal to z.
  const Eigen::Vector3d down = -up;
  const Eigen::Vector3d y_raw = down - z * z.dot(down);
  if (!(y_raw.norm() > 1e-12 * std::max(1.0, down.norm()))) {
    throw std::invalid_argument(
        "PinholeCamera::LookAt: up is parallel to the view direction");
  }
  const Eigen::Vector3d y = y_raw.normalized();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  R_ = R;
  t_ = -R * eye;
}

bool PinholeCamera::ProjectCameraPoint(
    const Eigen::Vector3d& p, Eigen::Vector2d* pixel,
    Eigen::Matrix<double, 2, 3>* jacobian) const {
  if (!p.allFinite() || !(p.z() > kMinProjectionDepth)) return false;
  const double iz = 1.0 / p.z();
  const double u = fx_ * p.x() * iz + cx_;
  const double v = fy_ * p.y() * iz + cy_;
  if (!std::isfinite(u) || !std::isfinite(v)) return false;
  if (pixel != nullptr) *pixel = Eigen::Vector2d(u, v);
  if (jacobian != nullptr) {
    *jacobian << fx_ * iz, 0.0, -fx_ * p.x() * iz * iz,  //
        0.0, fy_ * iz, -fy_ * p.y() * iz * iz;
  }
  return true;
}

bool PinholeCamera::Project(const Eigen::Vector3d& world,
                            Eigen::Vector2d* pixel,
                            Eigen::Matrix<double, 2, 3>* jacobian) const {
  Eigen::Matrix<double, 2, 3> d_camera;
  if (!ProjectCameraPoint(ToCamera(world), pixel,
                          jacobian ? &d_camera : nullptr))
    return false;
  if (jacobian != nullptr) *jacobian = d_camera * R_;
  return true;
}

Eigen::Vector3d PinholeCamera::Unproject(const Eigen::Vector2d& pixel,
                                         double depth) const {
  const Eigen::Vector3d camera((pixel.x() - cx_) / fx_ * depth,
                               (pixel.y() - cy_) / fy_ * depth, depth);
  return R_.transpose() * (camera - t_);
}

bool PinholeCamera::InImage(const Eigen::Vector2d& pixel) const {
  return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width_ - 0.5 &&
         pixel.y() < height_ - 0.5;
}

PinholeCamera FramingCamera(const std::vector<Eigen::Vector3d>& points,
                            int width, int height, double yaw_deg,
                            double pitch_deg, double vertical_fov_deg) {
  PinholeCamera camera =
      PinholeCamera::FromFieldOfView(width, height, vertical_fov_deg);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(HUGE_VAL);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-HUGE_VAL);
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 1.0;
  if (lo.x() <= hi.x()) {
    center = 0.5 * (lo + hi);
    radius = 0.5 * (hi - lo).norm();
    if (!(radius > 0.0)) radius = std::max(1e-3, 1e-3 * center.norm());
  }
  // The sphere fits the narrower of the two fields of view, with a margin.
  const double half_fov_y = 0.5 * vertical_fov_deg * M_PI / 180.0;
  const double half_fov_x = std::atan(std::tan(half_fov_y) * width / height);
  const double distance =
      1.1 * radius / std::sin(std::min(half_fov_x, half_fov_y));
  const double yaw = yaw_deg * M_PI / 180.0;
  const double pitch = pitch_deg * M_PI / 180.0;
  const Eigen::Vector3d direction(std::sin(yaw) * std::cos(pitch),
                                  std::sin(pitch),
                                  std::cos(yaw) * std::cos(pitch));
  const Eigen::Vector3d up(-std::sin(yaw) * std::sin(pitch), std::cos(pitch),
                           -std::cos(yaw) * std::sin(pitch));
  camera.LookAt(center + distance * direction, center, up);
  return camera;
}

Eigen::Matrix3d RotationFromQuaternion(double w, double x, double y, double z) {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  if (!std::isfinite(n) || !(n > 0.0)) {
    throw std::invalid_argument(
        "RotationFromQuaternion: zero or non-finite quaternion");
  }
  return Eigen::Quaterniond(w / n, x / n, y / n, z / n).toRotationMatrix();
}

}  // namespace dag
