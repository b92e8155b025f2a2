// The software renderer: coverage, z-buffer, shading, textures, overlays.
#include "dag/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace {

// A camera at the origin looking down +z (identity pose), 100x80 pixels.
dag::PinholeCamera Camera() {
  return dag::PinholeCamera(100.0, 100.0, 49.5, 39.5, 100, 80);
}

// A square of half-size h at depth z, counter-clockwise as the camera sees it
// (image y points down, so that is clockwise in x-y with y up).
dag::Mesh Square(double h, double z) {
  dag::Mesh mesh;
  mesh.vertices = {{-h, -h, z}, {-h, h, z}, {h, h, z}, {h, -h, z}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  mesh.uvs = {{0, 1}, {0, 0}, {1, 0}, {1, 1}};
  return mesh;
}

TEST(RenderTest, FillsTheProjectedSquareWithDepth) {
  dag::Renderer r(Camera(), cv::Vec3b(1, 2, 3));
  dag::RenderOptions options;
  options.color = cv::Vec3b(200, 200, 200);
  EXPECT_EQ(r.DrawMesh(Square(0.1, 1.0), options), 2);
  // The square spans 100 * 0.1 / 1.0 = 10 pixels either side of the centre.
  EXPECT_NE(r.image().at<cv::Vec3b>(40, 50), cv::Vec3b(1, 2, 3));
  EXPECT_NE(r.image().at<cv::Vec3b>(31, 41), cv::Vec3b(1, 2, 3));
  EXPECT_EQ(r.image().at<cv::Vec3b>(40, 65), cv::Vec3b(1, 2, 3));
  EXPECT_EQ(r.image().at<cv::Vec3b>(20, 50), cv::Vec3b(1, 2, 3));
  EXPECT_NEAR(r.depth().at<double>(40, 50), 1.0, 1e-12);
  EXPECT_TRUE(std::isinf(r.depth().at<double>(0, 0)));
  EXPECT_NEAR(r.DepthAt(Eigen::Vector2d(50.2, 39.8)), 1.0, 1e-12);
  EXPECT_TRUE(std::isinf(r.DepthAt(Eigen::Vector2d(-3, 5))));
}

TEST(RenderTest, NearerSurfacesWinWhateverTheOrder) {
  dag::RenderOptions red, blue;
  red.color = cv::Vec3b(0, 0, 255);
  blue.color = cv::Vec3b(255, 0, 0);
  red.ambient = blue.ambient = 1.0;  // unshaded colours
  for (bool near_first : {true, false}) {
    dag::Renderer r(Camera());
    if (near_first) {
      r.DrawMesh(Square(0.1, 1.0), red);
      r.DrawMesh(Square(0.5, 2.0), blue);
    } else {
      r.DrawMesh(Square(0.5, 2.0), blue);
      r.DrawMesh(Square(0.1, 1.0), red);
    }
    EXPECT_EQ(r.image().at<cv::Vec3b>(40, 50), cv::Vec3b(0, 0, 255));
    EXPECT_EQ(r.image().at<cv::Vec3b>(40, 70), cv::Vec3b(255, 0, 0));
  }
}

TEST(RenderTest, FlatAndGouraudAgreeOnAPlaneAndLightMatters) {
  dag::RenderOptions flat, gouraud;
  flat.shading = dag::Shading::kFlat;
  gouraud.shading = dag::Shading::kGouraud;
  dag::Renderer a(Camera()), b(Camera());
  a.DrawMesh(Square(0.2, 1.0), flat);
  b.DrawMesh(Square(0.2, 1.0), gouraud);
  EXPECT_EQ(a.image().at<cv::Vec3b>(40, 50), b.image().at<cv::Vec3b>(40, 50));
  dag::RenderOptions head_on = flat, grazing = flat;
  head_on.light = Eigen::Vector3d(0, 0, -1);
  grazing.light = Eigen::Vector3d(1, 0, -0.1);
  dag::Renderer c(Camera()), d(Camera());
  c.DrawMesh(Square(0.2, 1.0), head_on);
  d.DrawMesh(Square(0.2, 1.0), grazing);
  EXPECT_GT(c.image().at<cv::Vec3b>(40, 50)[0],
            d.image().at<cv::Vec3b>(40, 50)[0]);
}

TEST(RenderTest, BackFacesAreCulledOnRequest) {
  dag::Mesh reversed = Square(0.2, 1.0);
  for (dag::Triangle& t : reversed.triangles) std::swap(t[1], t[2]);
  dag::RenderOptions options;
  options.cull_back_faces = true;
  dag::Renderer r(Camera());
  EXPECT_EQ(r.DrawMesh(reversed, options), 0);
  EXPECT_EQ(r.DrawMesh(Square(0.2, 1.0), options), 2);
  options.cull_back_faces = false;
  dag::Renderer two_sided(Camera());
  EXPECT_EQ(two_sided.DrawMesh(reversed, options), 2);
}

TEST(RenderTest, TexturesFollowTheUvs) {
  // Left half of the texture red, right half green.
  cv::Mat texture(8, 8, CV_8UC3, cv::Scalar(0, 0, 255));
  texture(cv::Rect(4, 0, 4, 8)).setTo(cv::Scalar(0, 255, 0));
  dag::RenderOptions options;
  options.texture = &texture;
  options.ambient = 1.0;
  dag::Renderer r(Camera());
  r.DrawMesh(Square(0.2, 1.0), options);
  EXPECT_EQ(r.image().at<cv::Vec3b>(40, 35), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(r.image().at<cv::Vec3b>(40, 65), cv::Vec3b(0, 255, 0));
  cv::Mat wrong(4, 4, CV_32FC1);
  options.texture = &wrong;
  EXPECT_THROW(r.DrawMesh(Square(0.2, 1.0), options), std::invalid_argument);
}

TEST(RenderTest, DegenerateGeometryIsSkippedNotDrawn) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  dag::Mesh mesh;
  mesh.vertices = {
      {0, 0, -1},  {1, 0, 1},   {0, 1, 1},     // one corner behind the camera
      {nan, 0, 1}, {0.1, 0, 1}, {0, 0.1, 1},   // not finite
      {0, 0, 1},   {0.1, 0, 1}, {0.2, 0, 1}};  // zero area
  mesh.triangles = {{0, 1, 2}, {3, 4, 5}, {6, 7, 8}};
  dag::Renderer r(Camera());
  EXPECT_EQ(r.DrawMesh(mesh), 0);
  EXPECT_EQ(r.DrawMesh(dag::Mesh()), 0);
  r.DrawWireframe(mesh, cv::Vec3b(255, 255, 255));
  r.DrawPoints(mesh.vertices, cv::Vec3b(255, 255, 255));
}

TEST(RenderTest, WireframeAndPointsRespectTheDepthTest) {
  dag::Renderer r(Camera());
  dag::RenderOptions options;
  options.color = cv::Vec3b(10, 10, 10);
  options.ambient = 1.0;
  r.DrawMesh(Square(0.3, 1.0), options);
  // An edge and a point behind the square are hidden, in front they are drawn.
  r.DrawWireframe(Square(0.1, 2.0), cv::Vec3b(255, 255, 255));
  r.DrawPoints({Eigen::Vector3d(0, 0, 2.0)}, cv::Vec3b(0, 255, 0), 1, true);
  EXPECT_EQ(r.image().at<cv::Vec3b>(40, 50), cv::Vec3b(10, 10, 10));
  r.DrawWireframe(Square(0.1, 0.5), cv::Vec3b(255, 255, 255));
  EXPECT_EQ(r.image().at<cv::Vec3b>(40, 30),
            cv::Vec3b(255, 255, 255));  // left edge x = -0.1/0.5
  r.DrawPoints({Eigen::Vector3d(0, 0, 0.9)}, cv::Vec3b(0, 255, 0), 1, true);
  EXPECT_EQ(r.image().at<cv::Vec3b>(40, 50), cv::Vec3b(0, 255, 0));
}

TEST(RenderTest, DrawsOverABackground) {
  cv::Mat frame(80, 100, CV_8UC1, cv::Scalar(77));
  dag::Renderer r(Camera(), frame);
  EXPECT_EQ(r.image().type(), CV_8UC3);
  EXPECT_EQ(r.image().at<cv::Vec3b>(0, 0), cv::Vec3b(77, 77, 77));
  EXPECT_THROW(dag::Renderer(Camera(), cv::Mat(10, 10, CV_8UC3)),
               std::invalid_argument);
}

}  // namespace

namespace {

TEST(RenderTest, RemembersWhichTriangleIsSeen) {
  dag::Renderer r(Camera());
  r.DrawDepth(Square(0.1, 1.0));
  const int t = r.TriangleAt(Eigen::Vector2d(52.0, 36.0));
  EXPECT_TRUE(t == 0 || t == 1);
  EXPECT_EQ(r.TriangleAt(Eigen::Vector2d(2.0, 2.0)), -1);
  EXPECT_EQ(r.TriangleAt(Eigen::Vector2d(-20.0, 2.0)), -1);
  r.ClearDepth();
  EXPECT_EQ(r.TriangleAt(Eigen::Vector2d(52.0, 36.0)), -1);
}

}  // namespace

// Landmark labels (dag-render --landmarks): crowded anchors, such as the face's
// eye corners and mouth or the hand's fingertips, get boxes that overlap
// neither each other nor any marker, inside the picture.
TEST(RenderTest, LabelsOfCrowdedAnchorsDoNotOverlap) {
  std::vector<cv::Point> anchors;
  std::vector<cv::Size> sizes;
  for (int i = 0; i < 14; ++i) {  // a 3 x 5 cluster, 12 px apart
    anchors.emplace_back(90 + 12 * (i % 3), 110 + 12 * (i / 3));
    sizes.emplace_back(60 + 3 * i, 11);
  }
  const cv::Size image(240, 280);
  const int radius = 3;
  const std::vector<cv::Rect> boxes = dag::PlaceLabels(anchors, sizes, image, radius);
  ASSERT_EQ(boxes.size(), anchors.size());
  for (size_t i = 0; i < boxes.size(); ++i) {
    EXPECT_EQ(boxes[i].size(), sizes[i]);
    EXPECT_EQ(boxes[i] & cv::Rect(0, 0, image.width, image.height), boxes[i]) << i;
    for (size_t j = 0; j < boxes.size(); ++j) {
      if (j != i) EXPECT_EQ((boxes[i] & boxes[j]).area(), 0) << i << " " << j;
    }
    for (const cv::Point& a : anchors) {
      const cv::Rect disc(a.x - radius, a.y - radius, 2 * radius + 1, 2 * radius + 1);
      EXPECT_EQ((boxes[i] & disc).area(), 0) << i;
    }
  }
  EXPECT_EQ(dag::PlaceLabels(anchors, sizes, image, radius), boxes);
}

TEST(RenderTest, ALoneLabelSitsBesideItsAnchorAwayFromTheOthers) {
  // two anchors far apart: each label right beside its own, on the outer side
  const std::vector<cv::Point> anchors = {{60, 100}, {180, 100}};
  const std::vector<cv::Size> sizes = {{40, 10}, {40, 10}};
  const std::vector<cv::Rect> boxes =
      dag::PlaceLabels(anchors, sizes, cv::Size(240, 200), 3);
  EXPECT_LE(boxes[0].x + boxes[0].width, 60);  // left of the left anchor
  EXPECT_GE(boxes[1].x, 180);                  // right of the right one
  for (int i = 0; i < 2; ++i) {
    const int gx = std::max({boxes[i].x - anchors[i].x,
                             anchors[i].x - (boxes[i].x + boxes[i].width), 0});
    EXPECT_LE(gx, 8) << i;
    EXPECT_LE(boxes[i].y, anchors[i].y);
    EXPECT_GE(boxes[i].y + boxes[i].height, anchors[i].y);
  }
}

TEST(RenderTest, PlaceLabelsWantsASizePerAnchor) {
  EXPECT_THROW(dag::PlaceLabels({{1, 1}}, {}, cv::Size(10, 10), 1),
               std::invalid_argument);
}
