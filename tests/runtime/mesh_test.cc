// OBJ reading and writing, vertex normals.
#include "dag/mesh.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace {

dag::Mesh Parse(const std::string& text) {
  std::istringstream in(text);
  return dag::ParseObj(in, "test.obj");
}

TEST(ObjTest, ReadsEveryFaceForm) {
  const dag::Mesh mesh = Parse(
      "# a comment\n"
      "o thing\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\r\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0.5 0.25\n"
      "vn 0 0 1\n"
      "f 1 2 3\n"
      "f 1/1 3/3 4/4\n"
      "f 1/1/1 2/2/1 5/4/1\n"
      "f 2//1 3//1 5//1\n"
      "f -5 -4 -3 -2\n");  // a quad, relative indices: fanned into two
                           // triangles
  ASSERT_EQ(mesh.vertices.size(), 5u);
  EXPECT_EQ(mesh.vertices[4], Eigen::Vector3d(0, 0, 1));
  ASSERT_EQ(mesh.triangles.size(), 6u);
  EXPECT_EQ(mesh.triangles[1], (dag::Triangle{0, 2, 3}));
  EXPECT_EQ(mesh.triangles[4], (dag::Triangle{0, 1, 2}));
  EXPECT_EQ(mesh.triangles[5], (dag::Triangle{0, 2, 3}));
  ASSERT_TRUE(mesh.has_uvs());
  EXPECT_EQ(mesh.uvs[3], Eigen::Vector2d(0.5, 0.25));
  EXPECT_EQ(mesh.uvs[4], Eigen::Vector2d(0.5, 0.25));  // first corner wins
  EXPECT_EQ(mesh.uvs[1], Eigen::Vector2d(1, 0));
}

TEST(ObjTest, MalformedInputNamesTheLine) {
  for (const char* bad :
       {"v 0 0\n", "v 0 0 x\n", "v 0 0 0\nf 1 2\n", "v 0 0 0\nf 1 1 2\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "v 0 0 0\nf -2 1 1\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/4 2 3\n", "v 0 0 0\nf 1a 1 1\n"}) {
    try {
      Parse(bad);
      ADD_FAILURE() << "no error for: " << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("test.obj:", 0), 0u) << e.what();
    }
  }
  EXPECT_THROW(dag::ReadObj("/nonexistent/mesh.obj"), std::runtime_error);
}

TEST(ObjTest, WriteThenReadGivesTheSameMesh) {
  dag::Mesh mesh;
  mesh.vertices = {{0.1, 0.2, 0.3}, {1.0 / 3.0, -2.0, 1e-9}, {5.0, 6.0, 7.0}};
  mesh.triangles = {{0, 1, 2}, {2, 1, 0}};
  mesh.uvs = {{0, 0}, {1, 0}, {0.25, 0.75}};
  const std::string path = ::testing::TempDir() + "/dag_mesh_test.obj";
  dag::WriteObj(path, mesh);
  const dag::Mesh back = dag::ReadObj(path);
  EXPECT_EQ(back.vertices, mesh.vertices);  // 17 digits: exact
  EXPECT_EQ(back.triangles, mesh.triangles);
  EXPECT_EQ(back.uvs, mesh.uvs);
  std::remove(path.c_str());
  EXPECT_THROW(dag::WriteObj("/nonexistent/dir/out.obj", mesh),
               std::runtime_error);
}

TEST(MeshTest, VertexNormalsFollowTheWinding) {
  const dag::Mesh mesh =
      Parse("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\nf 1 2 3 4\n");
  const std::vector<Eigen::Vector3d> normals = dag::VertexNormals(mesh);
  for (int v = 0; v < 4; ++v)
    EXPECT_TRUE(normals[v].isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_EQ(normals[4], Eigen::Vector3d::Zero());  // in no triangle
}

}  // namespace
