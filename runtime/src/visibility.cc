#include "dag/visibility.h"

#include <algorithm>
#include <cmath>

#include "dag/render.h"

namespace dag {

std::vector<bool> ComputeVisibility(const PinholeCamera& camera,
                                    const Mesh& mesh,
                                    const VisibilityOptions& options) {
  const size_t n = mesh.vertices.size();
  std::vector<bool> visible(n, false);
  if (n == 0) return visible;
  // Back-face test: a vertex of triangles needs one whose front faces the
  // camera.
  std::vector<char> in_triangle(n, 0);
  std::vector<char> front(n, 0);
  for (const Triangle& t : mesh.triangles) {
    const Eigen::Vector3d p0 = camera.ToCamera(mesh.vertices[t[0]]);
    const Eigen::Vector3d normal =
        (camera.ToCamera(mesh.vertices[t[1]]) - p0)
            .cross(camera.ToCamera(mesh.vertices[t[2]]) - p0);
    const bool faces_camera = normal.dot(p0) < 0.0;
    for (int k = 0; k < 3; ++k) {
      in_triangle[t[k]] = 1;
      if (faces_camera) front[t[k]] = 1;
    }
  }
  // Depth test against the mesh's own surface, seen from both sides.
  Renderer depth(camera);
  depth.DrawDepth(mesh, /*cull_back_faces=*/false);
  for (size_t v = 0; v < n; ++v) {
    if (options.back_face_test && in_triangle[v] && !front[v]) continue;
    const Eigen::Vector3d p = camera.ToCamera(mesh.vertices[v]);
    Eigen::Vector2d pixel;
    if (!camera.ProjectCameraPoint(p, &pixel) || !camera.InImage(pixel))
      continue;
    visible[v] = depth.PassesDepthTest(pixel, p.z(), options.depth_tolerance);
  }
  return visible;
}

std::vector<std::optional<SurfacePoint>> PickSurfacePoints(
    const PinholeCamera& camera, const Mesh& mesh,
    const std::vector<Eigen::Vector2d>& pixels) {
  std::vector<std::optional<SurfacePoint>> points(pixels.size());
  Renderer depth(camera);
  depth.DrawDepth(mesh, /*cull_back_faces=*/false);
  const Eigen::Vector3d eye = camera.Center();
  for (size_t i = 0; i < pixels.size(); ++i) {
    if (!pixels[i].allFinite()) continue;
    const int t = depth.TriangleAt(pixels[i]);
    if (t < 0) continue;
    const Triangle& tri = mesh.triangles[t];
    const Eigen::Vector3d& a = mesh.vertices[tri[0]];
    const Eigen::Vector3d e1 = mesh.vertices[tri[1]] - a;
    const Eigen::Vector3d e2 = mesh.vertices[tri[2]] - a;
    // The viewing ray through the pixel (not the pixel centre the z-buffer was
    // sampled at) meets the triangle's plane at a + u e1 + v e2.
    const Eigen::Vector3d ray = camera.Unproject(pixels[i], 1.0) - eye;
    const Eigen::Vector3d h = ray.cross(e2);
    const double det = e1.dot(h);
    if (!(std::fabs(det) > 1e-300)) continue;  // seen edge-on
    const Eigen::Vector3d s = eye - a;
    double u = s.dot(h) / det;
    double v = ray.dot(s.cross(e1)) / det;
    // The nearest pixel centre was inside; the exact pixel may be just outside.
    u = std::max(0.0, u);
    v = std::max(0.0, v);
    if (u + v > 1.0) {
      const double sum = u + v;
      u /= sum;
      v /= sum;
    }
    if (!std::isfinite(u) || !std::isfinite(v)) continue;
    points[i] = SurfacePoint{{{tri[0], tri[1], tri[2]}}, {{1.0 - u - v, u, v}}};
  }
  return points;
}

std::vector<int> VisibleNodes(const PinholeCamera& camera, const Mesh& mesh,
                              const VisibilityOptions& options) {
  const std::vector<bool> visible = ComputeVisibility(camera, mesh, options);
  std::vector<int> nodes;
  for (size_t v = 0; v < visible.size(); ++v) {
    if (visible[v]) nodes.push_back(static_cast<int>(v));
  }
  return nodes;
}

}  // namespace dag
