// The pinhole camera: projection and its Jacobian, poses, degenerate inputs.
#include "dag/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace {

dag::PinholeCamera TestCamera() {
  dag::PinholeCamera camera(500.0, 520.0, 320.0, 240.0, 640, 480);
  camera.SetPose(dag::RotationFromQuaternion(0.9, 0.1, -0.2, 0.05),
                 Eigen::Vector3d(0.1, -0.2, 3.0));
  return camera;
}

TEST(CameraTest, ProjectsThroughTheIntrinsics) {
  const dag::PinholeCamera camera(500.0, 520.0, 320.0, 240.0, 640, 480);
  Eigen::Vector2d pixel;
  ASSERT_TRUE(
      camera.ProjectCameraPoint(Eigen::Vector3d(0.2, -0.1, 2.0), &pixel));
  EXPECT_DOUBLE_EQ(pixel.x(), 320.0 + 500.0 * 0.1);
  EXPECT_DOUBLE_EQ(pixel.y(), 240.0 - 520.0 * 0.05);
  EXPECT_TRUE(camera.InImage(pixel));
  EXPECT_FALSE(camera.InImage(Eigen::Vector2d(640.0, 10.0)));
}

TEST(CameraTest, JacobianMatchesFiniteDifferences) {
  const dag::PinholeCamera camera = TestCamera();
  const Eigen::Vector3d world(0.3, 0.4, -0.5);
  Eigen::Vector2d pixel;
  Eigen::Matrix<double, 2, 3> jacobian;
  ASSERT_TRUE(camera.Project(world, &pixel, &jacobian));
  for (int a = 0; a < 3; ++a) {
    const double h = 1e-6;
    Eigen::Vector3d plus = world, minus = world;
    plus[a] += h;
    minus[a] -= h;
    Eigen::Vector2d pp, pm;
    ASSERT_TRUE(camera.Project(plus, &pp));
    ASSERT_TRUE(camera.Project(minus, &pm));
    const Eigen::Vector2d numeric = (pp - pm) / (2 * h);
    EXPECT_NEAR(jacobian(0, a), numeric.x(), 1e-5);
    EXPECT_NEAR(jacobian(1, a), numeric.y(), 1e-5);
  }
}

TEST(CameraTest, PointsBehindTheCameraAreNotProjectable) {
  const dag::PinholeCamera camera(500.0, 500.0, 320.0, 240.0, 640, 480);
  Eigen::Vector2d pixel(-7.0, -7.0);
  Eigen::Matrix<double, 2, 3> jacobian =
      Eigen::Matrix<double, 2, 3>::Constant(-7.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(0.1, 0.2, -1.0), Eigen::Vector3d(0.1, 0.2, 0.0),
        Eigen::Vector3d(1.0, 1.0, 1e-12), Eigen::Vector3d(nan, 0.0, 1.0),
        Eigen::Vector3d(0.0, 0.0, HUGE_VAL),
        Eigen::Vector3d(1e300, 0.0, 1e-8)}) {
    EXPECT_FALSE(camera.ProjectCameraPoint(p, &pixel, &jacobian))
        << p.transpose();
  }
  EXPECT_EQ(pixel, Eigen::Vector2d(-7.0, -7.0));  // untouched
  EXPECT_TRUE((jacobian.array() == -7.0).all());
}

TEST(CameraTest, LookAtCentresTheTargetWithUpUp) {
  dag::PinholeCamera camera =
      dag::PinholeCamera::FromFieldOfView(640, 480, 50.0);
  const Eigen::Vector3d target(0.1, 0.2, 0.3);
  camera.LookAt(Eigen::Vector3d(1.0, 0.5, 4.0), target,
                Eigen::Vector3d::UnitY());
  Eigen::Vector2d centre, above;
  ASSERT_TRUE(camera.Project(target, &centre));
  EXPECT_NEAR(centre.x(), camera.cx(), 1e-9);
  EXPECT_NEAR(centre.y(), camera.cy(), 1e-9);
  ASSERT_TRUE(camera.Project(target + Eigen::Vector3d(0.0, 0.1, 0.0), &above));
  EXPECT_LT(above.y(), centre.y());
  EXPECT_NEAR((camera.Center() - Eigen::Vector3d(1.0, 0.5, 4.0)).norm(), 0.0,
              1e-12);
  const Eigen::Vector3d back =
      camera.Unproject(centre, (target - camera.Center()).norm());
  EXPECT_NEAR((back - target).norm(), 0.0, 1e-9);
}

TEST(CameraTest, DegenerateSetupsAreErrors) {
  dag::PinholeCamera camera;
  EXPECT_THROW(camera.LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                             Eigen::Vector3d::UnitY()),
               std::invalid_argument);
  EXPECT_THROW(camera.LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY(),
                             Eigen::Vector3d::UnitY()),
               std::invalid_argument);
  EXPECT_THROW(camera.SetPose(2.0 * Eigen::Matrix3d::Identity(),
                              Eigen::Vector3d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(dag::PinholeCamera(0.0, 1.0, 0.0, 0.0, 10, 10),
               std::invalid_argument);
  EXPECT_THROW(dag::PinholeCamera(1.0, 1.0, 0.0, 0.0, 0, 10),
               std::invalid_argument);
  EXPECT_THROW(dag::PinholeCamera::FromFieldOfView(10, 10, 180.0),
               std::invalid_argument);
}

TEST(CameraTest, QuaternionsAreNormalisedAndZeroIsAnError) {
  const Eigen::Matrix3d R = dag::RotationFromQuaternion(2.0, 0.0, 0.0, 0.0);
  EXPECT_TRUE(R.isApprox(Eigen::Matrix3d::Identity()));
  const Eigen::Matrix3d Rz =
      dag::RotationFromQuaternion(std::cos(0.5), 0.0, 0.0, std::sin(0.5));
  EXPECT_NEAR(Rz(0, 0), std::cos(1.0), 1e-15);
  EXPECT_NEAR(Rz(1, 0), std::sin(1.0), 1e-15);
  EXPECT_THROW(dag::RotationFromQuaternion(0.0, 0.0, 0.0, 0.0),
               std::invalid_argument);
  EXPECT_THROW(dag::RotationFromQuaternion(std::nan(""), 0.0, 0.0, 1.0),
               std::invalid_argument);
}

}  // namespace

namespace {

TEST(FramingCameraTest, EveryPointIsInTheImage) {
  const std::vector<Eigen::Vector3d> points = {
      {-70, -114, -57},
      {70, 76, 23},
      {0, 0, 10},
      {HUGE_VAL, 0, 0}};  // non-finite: ignored
  for (double yaw : {0.0, 30.0, -90.0, 180.0}) {
    for (double pitch : {0.0, 20.0, -45.0}) {
      const dag::PinholeCamera camera =
          dag::FramingCamera(points, 320, 240, yaw, pitch);
      for (int i = 0; i < 3; ++i) {
        Eigen::Vector2d pixel;
        ASSERT_TRUE(camera.Project(points[i], &pixel)) << yaw << " " << pitch;
        EXPECT_TRUE(camera.InImage(pixel))
            << yaw << " " << pitch << ": " << pixel.transpose();
      }
    }
  }
  // From the front, +y is up in the image and +x to the right.
  const dag::PinholeCamera front = dag::FramingCamera(points, 320, 240);
  Eigen::Vector2d a, b;
  ASSERT_TRUE(front.Project(Eigen::Vector3d(0, 50, 0), &a));
  ASSERT_TRUE(front.Project(Eigen::Vector3d(30, 0, 0), &b));
  EXPECT_LT(a.y(), front.cy());
  EXPECT_GT(b.x(), front.cx());
}

TEST(FramingCameraTest, DegeneratePointSetsStillGiveACamera) {
  EXPECT_NO_THROW(dag::FramingCamera({}, 100, 100));
  EXPECT_NO_THROW(dag::FramingCamera({Eigen::Vector3d(1, 2, 3)}, 100, 100));
  EXPECT_NO_THROW(
      dag::FramingCamera({Eigen::Vector3d(NAN, 0, 0)}, 100, 100, 0.0, 90.0));
}

TEST(FramingCameraTest, YawPitchAndDistanceAreTheDocumentedOnes) {
  // spec/cli.md (dag-render): from +z with +y up; --yaw 90 looks from +x;
  // a positive --pitch from above; the eye 1.1 times the distance at which the
  // box's bounding sphere fills the narrower field of view (30 degrees high).
  const std::vector<Eigen::Vector3d> box = {{-1, 0, -1}, {1, 2, 1}};
  const Eigen::Vector3d center(0, 1, 0);
  const auto depth = [](const dag::PinholeCamera& c, const Eigen::Vector3d& p) {
    return c.ToCamera(p).z();
  };
  const auto pixel = [](const dag::PinholeCamera& c, const Eigen::Vector3d& p) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(c.Project(p, &uv));
    return uv;
  };
  const double distance = 1.1 * std::sqrt(3.0) /
                          std::sin(15.0 * M_PI / 180.0);  // 4:3: fov y narrower
  const Eigen::Vector2d middle(159.5, 119.5);
  const struct {
    double yaw, pitch;
    Eigen::Vector3d eye, right, up;
  } views[] = {
      {0, 0, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}},
      {90, 0, {1, 0, 0}, {0, 0, -1}, {0, 1, 0}},
      {-90, 0, {-1, 0, 0}, {0, 0, 1}, {0, 1, 0}},
      {0, 90, {0, 1, 0}, {1, 0, 0}, {0, 0, -1}},
      {90,
       30,
       {std::cos(M_PI / 6), 0.5, 0},
       {0, 0, -1},
       {-0.5, std::cos(M_PI / 6), 0}},
  };
  for (const auto& v : views) {
    SCOPED_TRACE(testing::Message() << "yaw " << v.yaw << " pitch " << v.pitch);
    const dag::PinholeCamera c =
        dag::FramingCamera(box, 320, 240, v.yaw, v.pitch);
    const Eigen::Vector3d eye = c.Unproject(middle, 0.0);
    EXPECT_LT((eye - (center + distance * v.eye)).norm(), 1e-9);
    EXPECT_LT((pixel(c, center) - middle).norm(), 1e-9);  // looks at the centre
    EXPECT_LT(depth(c, center + v.eye), depth(c, center - v.eye));
    EXPECT_GT(pixel(c, center + v.right).x(), middle.x() + 10);
    EXPECT_NEAR(pixel(c, center + v.right).y(), middle.y(), 1e-9);
    EXPECT_LT(pixel(c, center + v.up).y(), middle.y() - 10);  // image y is down
    EXPECT_NEAR(pixel(c, center + v.up).x(), middle.x(), 1e-9);
  }
}

}  // namespace
