// Per-frame visibility of normal nodes: back faces and occlusion.
#include "dag/visibility.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>

namespace {

// A unit cube centred at the origin, triangles counter-clockwise from outside.
dag::Mesh Cube() {
  dag::Mesh mesh;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.emplace_back(i % 2 ? 0.5 : -0.5, (i / 2) % 2 ? 0.5 : -0.5,
                               i / 4 ? 0.5 : -0.5);
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    mesh.triangles.push_back({q[0], q[1], q[2]});
    mesh.triangles.push_back({q[0], q[2], q[3]});
  }
  return mesh;
}

dag::PinholeCamera FrontCamera() {
  dag::PinholeCamera camera =
      dag::PinholeCamera::FromFieldOfView(320, 240, 40.0);
  camera.LookAt(Eigen::Vector3d(0.0, 0.0, 5.0), Eigen::Vector3d::Zero(),
                Eigen::Vector3d::UnitY());
  return camera;
}

TEST(VisibilityTest, TheFrontOfACubeIsVisibleItsBackIsNot) {
  const std::vector<int> visible = dag::VisibleNodes(FrontCamera(), Cube());
  EXPECT_EQ(visible,
            (std::vector<int>{4, 5, 6, 7}));  // z = +0.5, facing the camera
}

TEST(VisibilityTest, TheDepthTestAloneHidesTheBack) {
  dag::VisibilityOptions options;
  options.back_face_test = false;
  const std::vector<int> visible =
      dag::VisibleNodes(FrontCamera(), Cube(), options);
  EXPECT_EQ(visible, (std::vector<int>{4, 5, 6, 7}));
}

TEST(VisibilityTest, ATurnedCubeShowsItsSide) {
  dag::PinholeCamera camera = FrontCamera();
  camera.LookAt(Eigen::Vector3d(4.0, 1.0, 3.0), Eigen::Vector3d::Zero(),
                Eigen::Vector3d::UnitY());
  const std::vector<bool> visible = dag::ComputeVisibility(camera, Cube());
  EXPECT_TRUE(visible[7]);   // (+, +, +) is nearest
  EXPECT_FALSE(visible[0]);  // (-, -, -) is farthest
}

TEST(VisibilityTest, LoosePointsOnlyNeedTheDepthTest) {
  dag::Mesh mesh = Cube();
  mesh.vertices.emplace_back(0.0, 0.0, 0.0);   // inside the cube: hidden
  mesh.vertices.emplace_back(0.0, 0.0, 1.0);   // in front of it
  mesh.vertices.emplace_back(0.0, 0.0, 6.0);   // behind the camera
  mesh.vertices.emplace_back(30.0, 0.0, 0.0);  // outside the image
  const std::vector<bool> visible = dag::ComputeVisibility(FrontCamera(), mesh);
  EXPECT_FALSE(visible[8]);
  EXPECT_TRUE(visible[9]);
  EXPECT_FALSE(visible[10]);
  EXPECT_FALSE(visible[11]);
}

TEST(VisibilityTest, EmptyMeshGivesNothing) {
  EXPECT_TRUE(dag::ComputeVisibility(FrontCamera(), dag::Mesh()).empty());
  EXPECT_TRUE(dag::VisibleNodes(FrontCamera(), dag::Mesh()).empty());
}

}  // namespace

namespace {

TEST(PickSurfacePointsTest, FindsThePointSeenAtEachPixel) {
  const dag::Mesh cube = Cube();
  const dag::PinholeCamera camera = FrontCamera();
  const Eigen::Vector3d on_front(0.2, -0.1, 0.5);
  Eigen::Vector2d pixel;
  ASSERT_TRUE(camera.Project(on_front, &pixel));
  const std::vector<std::optional<dag::SurfacePoint>> picked =
      dag::PickSurfacePoints(
          camera, cube,
          {pixel, Eigen::Vector2d(2.0, 3.0), Eigen::Vector2d(NAN, 1.0),
           Eigen::Vector2d(-50, 0)});
  ASSERT_EQ(picked.size(), 4u);
  ASSERT_TRUE(picked[0].has_value());
  EXPECT_NEAR((picked[0]->At(cube) - on_front).norm(), 0.0, 1e-9);
  double sum = 0.0;
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(picked[0]->weights[k], 0.0);
    EXPECT_GE(picked[0]->nodes[k], 4);  // a node of the front face (z = +0.5)
    sum += picked[0]->weights[k];
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_FALSE(picked[1].has_value());  // background
  EXPECT_FALSE(picked[2].has_value());  // not a pixel
  EXPECT_FALSE(picked[3].has_value());  // outside the image
  EXPECT_TRUE(dag::PickSurfacePoints(camera, dag::Mesh(), {pixel})[0] ==
              std::nullopt);
}

TEST(SurfacePointTest, ANodeIsItself) {
  const dag::Mesh cube = Cube();
  EXPECT_EQ(dag::SurfacePoint::Node(6).At(cube), cube.vertices[6]);
}

}  // namespace
