// Which normal nodes the camera sees this frame: the tracker only asks image
// measurements of visible nodes (the paper's reason for keeping the topology).
#ifndef DAG_VISIBILITY_H_
#define DAG_VISIBILITY_H_

#include <optional>
#include <vector>

#include "dag/camera.h"
#include "dag/mesh.h"

namespace dag {

struct VisibilityOptions {
  // A node is hidden when its depth exceeds the z-buffer of the mesh's own
  // triangles at its pixel by more than this fraction of its depth.
  double depth_tolerance = 0.01;
  // A node of triangles must belong to at least one front-facing
  // (counter-clockwise as seen by the camera) triangle. Nodes of no triangle
  // skip this test.
  bool back_face_test = true;
};

// Per vertex: projectable (in front of the camera), inside the image, passing
// the back-face test and not occluded. An empty mesh gives an empty result.
std::vector<bool> ComputeVisibility(
    const PinholeCamera& camera, const Mesh& mesh,
    const VisibilityOptions& options = VisibilityOptions());
// For each pixel, the point of the mesh's surface seen there (nearest triangle,
// barycentric weights from the viewing ray), or nothing where the pixel shows
// no surface. The tracker attaches image features (KLT) to the model this way:
// the point then moves with the model.
std::vector<std::optional<SurfacePoint>> PickSurfacePoints(
    const PinholeCamera& camera, const Mesh& mesh,
    const std::vector<Eigen::Vector2d>& pixels);

// The indices of the visible vertices, ascending.
std::vector<int> VisibleNodes(
    const PinholeCamera& camera, const Mesh& mesh,
    const VisibilityOptions& options = VisibilityOptions());

}  // namespace dag

#endif  // DAG_VISIBILITY_H_
