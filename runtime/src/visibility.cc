#include "dag/visibility.h"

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
