// A triangle mesh (the model's topology with positions) and OBJ
// reading/writing.
#ifndef DAG_MESH_H_
#define DAG_MESH_H_

#include <Eigen/Core>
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
