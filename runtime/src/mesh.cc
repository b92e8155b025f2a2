#include "dag/mesh.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace dag {

Eigen::Vector3d SurfacePoint::At(const Mesh& mesh) const {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    if (weights[k] != 0.0) p += weights[k] * mesh.vertices.at(nodes[k]);
  }
  return p;
}

Mesh MeshFromPositions(const Model& model, const double* positions) {
  Mesh mesh;
  mesh.vertices.reserve(model.num_nodes());
  for (int i = 0; i < model.num_nodes(); ++i) {
    mesh.vertices.emplace_back(positions[3 * i], positions[3 * i + 1],
                               positions[3 * i + 2]);
  }
  mesh.triangles = model.triangles();
  return mesh;
}

std::vector<Eigen::Vector3d> VertexNormals(const Mesh& mesh) {
  std::vector<Eigen::Vector3d> normals(mesh.vertices.size(),
                                       Eigen::Vector3d::Zero());
  for (const Triangle& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d n =
        (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
    if (!n.allFinite()) continue;
    for (int k = 0; k < 3; ++k) normals[t[k]] += n;  // |n| is twice the area
  }
  for (Eigen::Vector3d& n : normals) {
    const double length = n.norm();
    n = length > 0.0 ? Eigen::Vector3d(n / length) : Eigen::Vector3d::Zero();
  }
  return normals;
}

namespace {

[[noreturn]] void ObjError(const std::string& origin, int line,
                           const std::string& message) {
  throw std::runtime_error(origin + ":" + std::to_string(line) + ": " +
                           message);
}

// An OBJ index (1-based, or negative counting back from the last element read).
int ResolveIndex(const std::string& text, int count, const std::string& origin,
                 int line, const char* what) {
  size_t used = 0;
  long value = 0;
  try {
    value = std::stol(text, &used);
  } catch (const std::exception&) {
    ObjError(origin, line,
             std::string("bad ") + what + " index '" + text + "'");
  }
  if (used != text.size() || value == 0) {
    ObjError(origin, line,
             std::string("bad ") + what + " index '" + text + "'");
  }
  const long index = value > 0 ? value - 1 : count + value;
  if (index < 0 || index >= count) {
    ObjError(origin, line,
             std::string(what) + " index " + text + " out of range (" +
                 std::to_string(count) + " defined so far)");
  }
  return static_cast<int>(index);
}

}  // namespace

Mesh ParseObj(std::istream& in, const std::string& origin) {
  Mesh mesh;
  std::vector<Eigen::Vector2d> texcoords;
  std::vector<int> vertex_uv;  // index into texcoords per vertex, -1 if none
  std::string text;
  int line = 0;
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    std::istringstream s(text);
    std::string tag;
    if (!(s >> tag) || tag[0] == '#') continue;
    if (tag == "v") {
      Eigen::Vector3d v;
      if (!(s >> v.x() >> v.y() >> v.z()) || !v.allFinite()) {
        ObjError(origin, line, "expected 'v x y z' with three finite numbers");
      }
      mesh.vertices.push_back(v);
      vertex_uv.push_back(-1);
    } else if (tag == "vt") {
      Eigen::Vector2d t;
      if (!(s >> t.x())) ObjError(origin, line, "expected 'vt u [v]'");
      if (!(s >> t.y())) t.y() = 0.0;
      texcoords.push_back(t);
    } else if (tag == "f") {
      std::vector<int> corners;
      std::string corner;
      while (s >> corner) {
        const size_t slash = corner.find('/');
        const int v = ResolveIndex(corner.substr(0, slash),
                                   static_cast<int>(mesh.vertices.size()),
                                   origin, line, "vertex");
        if (slash != std::string::npos) {
          const size_t slash2 = corner.find('/', slash + 1);
          const std::string t = corner.substr(
              slash + 1, slash2 == std::string::npos ? std::string::npos
                                                     : slash2 - slash - 1);
          if (!t.empty()) {
            const int ti = ResolveIndex(t, static_cast<int>(texcoords.size()),
                                        origin, line, "texture coordinate");
            if (vertex_uv[v] < 0) vertex_uv[v] = ti;
          }
        }
        corners.push_back(v);
      }
      if (corners.size() < 3)
        ObjError(origin, line, "a face needs at least three corners");
      for (size_t k = 1; k + 1 < corners.size(); ++k) {
        mesh.triangles.push_back({corners[0], corners[k], corners[k + 1]});
      }
    }
  }
  bool any_uv = false;
  for (int t : vertex_uv) any_uv = any_uv || t >= 0;
  if (any_uv) {
    mesh.uvs.resize(mesh.vertices.size(), Eigen::Vector2d::Zero());
    for (size_t v = 0; v < vertex_uv.size(); ++v) {
      if (vertex_uv[v] >= 0) mesh.uvs[v] = texcoords[vertex_uv[v]];
    }
  }
  return mesh;
}

Mesh ReadObj(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the OBJ file");
  return ParseObj(in, path);
}

void WriteObj(std::ostream& out, const Mesh& mesh) {
  char buf[128];
  out << "# " << mesh.vertices.size() << " vertices, " << mesh.triangles.size()
      << " triangles\n";
  for (const Eigen::Vector3d& v : mesh.vertices) {
    std::snprintf(buf, sizeof(buf), "v %.17g %.17g %.17g\n", v.x(), v.y(),
                  v.z());
    out << buf;
  }
  const bool uvs = mesh.has_uvs();
  if (uvs) {
    for (const Eigen::Vector2d& t : mesh.uvs) {
      std::snprintf(buf, sizeof(buf), "vt %.17g %.17g\n", t.x(), t.y());
      out << buf;
    }
  }
  for (const Triangle& t : mesh.triangles) {
    out << "f";
    for (int k = 0; k < 3; ++k) {
      out << ' ' << t[k] + 1;
      if (uvs) out << '/' << t[k] + 1;
    }
    out << '\n';
  }
}

void WriteObj(const std::string& path, const Mesh& mesh) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write the OBJ file");
  WriteObj(out, mesh);
  out.flush();
  if (!out)
    throw std::runtime_error(path + ": error while writing the OBJ file");
}

}  // namespace dag
