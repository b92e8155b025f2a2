// A small software renderer on OpenCV images: z-buffered triangles with flat or
// Gouraud shading and texture mapping, wireframes and point markers. The apps
// draw model overlays with it and render synthetic test sequences.
#ifndef DAG_RENDER_H_
#define DAG_RENDER_H_

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "dag/camera.h"
#include "dag/mesh.h"

namespace dag {

enum class Shading { kFlat, kGouraud };

struct RenderOptions {
  Shading shading = Shading::kGouraud;
  cv::Vec3b color = cv::Vec3b(150, 180, 215);  // BGR
  // Direction towards the light in camera coordinates (x right, y down, z
  // forward).
  Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.4, -1.0);
  double ambient = 0.25;  // intensity of surfaces facing away from the light
  // Skip triangles whose front (counter-clockwise) side faces away from the
  // camera; otherwise both sides are drawn and lit.
  bool cull_back_faces = false;
  // CV_8UC3, sampled (bilinearly, perspective-correct) at the mesh's per-vertex
  // UVs (OBJ convention: v = 0 is the bottom row) and modulated by the shading.
  const cv::Mat* texture = nullptr;
};

class Renderer {
 public:
  // A blank picture of the camera's size.
  explicit Renderer(const PinholeCamera& camera,
                    cv::Vec3b background = cv::Vec3b(0, 0, 0));
  // Draws over a copy of `background` (CV_8UC3, or CV_8UC1 converted to
  // colour), e.g. a video frame. Throws std::invalid_argument when its size is
  // not the camera's.
  Renderer(const PinholeCamera& camera, const cv::Mat& background);

  void Clear(cv::Vec3b background);
  void ClearDepth();

  // Z-buffered triangles. Triangles with a corner that is not projectable
  // (behind the camera) or not finite are skipped, never clipped. Returns how
  // many triangles were rasterised.
  int DrawMesh(const Mesh& mesh,
               const RenderOptions& options = RenderOptions());
  // The same into the z-buffer only (no colour), e.g. for visibility tests.
  int DrawDepth(const Mesh& mesh, bool cull_back_faces = false);
  // Triangle edges. With depth_test, pixels behind drawn surfaces (by more than
  // depth_tolerance, a fraction of the depth) are skipped.
  void DrawWireframe(const Mesh& mesh, cv::Vec3b color, bool depth_test = true,
                     double depth_tolerance = 0.005);
  // Filled discs at the points that project into the image.
  void DrawPoints(const std::vector<Eigen::Vector3d>& points, cv::Vec3b color,
                  int radius = 2, bool depth_test = false,
                  double depth_tolerance = 0.01);

  const PinholeCamera& camera() const { return camera_; }
  const cv::Mat& image() const { return image_; }
  cv::Mat& mutable_image() { return image_; }
  // Camera depth per pixel (CV_64FC1), +infinity where nothing was drawn.
  const cv::Mat& depth() const { return depth_; }
  // The triangle (index into the mesh last drawn there) seen at the pixel
  // nearest to `pixel`, or -1.
  int TriangleAt(const Eigen::Vector2d& pixel) const;
  // Depth at the pixel nearest to `pixel`; +infinity outside the image.
  double DepthAt(const Eigen::Vector2d& pixel) const;
  // True when a point at camera depth z at `pixel` is not behind the z-buffer
  // by more than depth_tolerance * z.
  bool PassesDepthTest(const Eigen::Vector2d& pixel, double z,
                       double depth_tolerance) const;

 private:
  template <typename Fragment>
  int Rasterize(const Mesh& mesh, bool cull_back_faces, Fragment&& fragment);

  PinholeCamera camera_;
  cv::Mat image_;      // CV_8UC3
  cv::Mat depth_;      // CV_64FC1
  cv::Mat triangles_;  // CV_32SC1, -1 where nothing was drawn
};

// Labels beside points (landmarks): for each anchor a box of the given size,
// inside `image`, overlapping no other box and no anchor's marker (a disc of
// `marker_radius`). Each box is put as near its anchor as that allows, on the
// side away from the anchors' centre if it can. A label that cannot be placed
// without overlap (too many for the picture) gets the candidate that overlaps
// least. Deterministic: the same input gives the same boxes.
std::vector<cv::Rect> PlaceLabels(const std::vector<cv::Point>& anchors,
                                  const std::vector<cv::Size>& sizes,
                                  cv::Size image, int marker_radius);

// Draws the texts at the boxes of PlaceLabels (font: FONT_HERSHEY_SIMPLEX at
// `scale`), with a thin line from the anchor to a box that is not beside it.
void DrawLabels(cv::Mat* image, const std::vector<cv::Point>& anchors,
                const std::vector<std::string>& texts, int marker_radius,
                double scale = 0.4);

}  // namespace dag

#endif  // DAG_RENDER_H_
