// A triangle mesh (the model's topology with positions) and OBJ
// reading/writing.
#ifndef DAG_MESH_H_
#define DAG_MESH_H_

#include <Eigen/Core>
#include <array>
#include <iosfwd>
#include <string>
#include <vector>

#include "dag/model.h"

namespace dag {

struct Mesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Triangle> triangles;   // counter-clockwise seen from the outside
  std::vector<Eigen::Vector2d> uvs;  // per vertex (empty, or one per vertex)

  bool has_uvs() const { return !uvs.empty() && uvs.size() == vertices.size(); }
};

// A point that moves with the model: the weighted sum of up to three normal
// nodes. A node is {n, n, n} with weights {1, 0, 0}; a point on a triangle has
// the triangle's nodes and its barycentric coordinates (see PickSurfacePoints).
struct SurfacePoint {
  std::array<int, 3> nodes{{0, 0, 0}};
  std::array<double, 3> weights{{1.0, 0.0, 0.0}};

  static SurfacePoint Node(int node) {
    return SurfacePoint{{{node, node, node}}, {{1.0, 0.0, 0.0}}};
  }
  // Its position on a mesh whose vertices are the model's nodes.
  Eigen::Vector3d At(const Mesh& mesh) const;
};

// The model's normal nodes at `positions` (3 per node) with its triangles.
Mesh MeshFromPositions(const Model& model, const double* positions);

// Area-weighted vertex normals (zero for a vertex of no or only degenerate
// triangles).
std::vector<Eigen::Vector3d> VertexNormals(const Mesh& mesh);

// OBJ: `v x y z`, `vt u v`, `f` with `i`, `i/t`, `i/t/n`, `i//n` corners and
// negative (relative) indices; polygons are fanned into triangles; other lines
// are ignored. UVs are per vertex: a vertex takes the texture coordinate of its
// first corner. Throws std::runtime_error "<origin>:<line>: <reason>" for
// malformed input.
Mesh ParseObj(std::istream& in, const std::string& origin = "<obj>");
Mesh ReadObj(const std::string& path);
// Writes v (and vt, with f i/i, when the mesh has UVs). Throws
// std::runtime_error when the file cannot be written.
void WriteObj(const std::string& path, const Mesh& mesh);
void WriteObj(std::ostream& out, const Mesh& mesh);

}  // namespace dag

#endif  // DAG_MESH_H_
