// The triangle mesh reader (io/mesh.h, docs/formats/mesh.md): PLY ascii and binary (both
// endians), OBJ with colours, texture coordinates and negative indices, fan triangulation, and
// one-line errors for bad input.
#include "io/mesh.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "io_test_util.h"

namespace pw::io {
namespace {

std::string Bytes(const void* p, size_t n) { return std::string(static_cast<const char*>(p), n); }

template <class T>
std::string Be(T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  std::string s;
  for (size_t i = sizeof(T); i-- > 0;) s.push_back(char(b[i]));
  return s;
}

const char* kAsciiQuad =
    "ply\nformat ascii 1.0\ncomment a unit quad\nelement vertex 4\nproperty float x\n"
    "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
    "property uchar blue\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0 255 0 0\n1 0 0 0 255 0\n1 1 0 0 0 255\n0 1 0 10 20 30\n4 0 1 2 3\n";

TEST(Mesh, PlyAsciiQuadIsFanned) {
  auto m = ParseMesh(kAsciiQuad, MeshFormat::kPly, "quad.ply");
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->vertices.size(), 4u);
  ASSERT_EQ(m->faces.size(), 2u);
  EXPECT_EQ(m->polygons, 1u);
  EXPECT_EQ((m->faces[0]), (std::array<uint32_t, 3>{0, 1, 2}));
  EXPECT_EQ((m->faces[1]), (std::array<uint32_t, 3>{0, 2, 3}));
  ASSERT_EQ(m->colors.size(), 4u);
  EXPECT_EQ(m->colors[0], (Rgb16{65535, 0, 0}));
  EXPECT_EQ(m->colors[3], (Rgb16{10 * 257, 20 * 257, 30 * 257}));
  EXPECT_EQ(m->vertices[2], (core::Vec3d{1, 1, 0}));
}

TEST(Mesh, PlyBinaryBothEndians) {
  const std::string head =
      "element vertex 3\nproperty double x\nproperty double y\nproperty double z\n"
      "element face 1\nproperty uchar flags\nproperty list uchar uint vertex_indices\n"
      "end_header\n";
  const double v[9] = {0, 0, 1, 2, 0, 1, 0, 3, 1.5};
  std::string le = "ply\nformat binary_little_endian 1.0\n" + head + Bytes(v, sizeof v);
  std::string be = "ply\nformat binary_big_endian 1.0\n" + head;
  for (double x : v) be += Be(x);
  const uint32_t idx[3] = {0, 1, 2};
  le += std::string(1, '\x07') + std::string(1, '\x03') + Bytes(idx, sizeof idx);
  be += std::string(1, '\x07') + std::string(1, '\x03');
  for (uint32_t i : idx) be += Be(i);
  for (const std::string& data : {le, be}) {
    auto m = ParseMesh(data, MeshFormat::kPly, "tri.ply");
    ASSERT_TRUE(m.ok()) << m.error().message;
    ASSERT_EQ(m->faces.size(), 1u);
    EXPECT_EQ(m->vertices[2], (core::Vec3d{0, 3, 1.5}));
    EXPECT_TRUE(m->colors.empty());
  }
  // Truncated in the face list.
  auto t = ParseMesh(le.substr(0, le.size() - 2), MeshFormat::kPly, "tri.ply");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().message, "tri.ply: face 0: truncated");
}

TEST(Mesh, ObjWithColoursTexturesAndNegativeIndices) {
  const std::string obj =
      "# a quad\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 0.5 0.5 0.5\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1 -1/-1/1\n";
  auto m = ParseMesh(obj, MeshFormat::kObj, "quad.obj");
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->faces.size(), 2u);
  EXPECT_EQ((m->faces[1]), (std::array<uint32_t, 3>{0, 2, 3}));
  ASSERT_EQ(m->corner_uv.size(), 2u);
  EXPECT_EQ((m->corner_uv[1]), (std::array<double, 6>{0, 0, 1, 1, 0, 1}));
  ASSERT_EQ(m->colors.size(), 4u);
  EXPECT_EQ(m->colors[1], (Rgb16{0, 65535, 0}));
  EXPECT_EQ(m->colors[3].r, 32768);
  // Without colours on every vertex, no colours; without vt on every face, no uv.
  auto n =
      ParseMesh("v 0 0 0\nv 1 0 0 1 1 1\nv 0 1 0\nvt 0 0\nf 1/1 2 3\n", MeshFormat::kObj, "a.obj");
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_TRUE(n->colors.empty());
  EXPECT_TRUE(n->corner_uv.empty());
}

TEST(Mesh, RepeatedIndicesAreCountedSkips) {
  auto m = ParseMesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 2\n", MeshFormat::kObj, "d.obj");
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->faces.size(), 1u);
  EXPECT_EQ(m->degenerate, 1u);
  auto all = ParseMesh("v 0 0 0\nv 1 0 0\nf 1 1 2\n", MeshFormat::kObj, "d.obj");
  ASSERT_FALSE(all.ok());
  EXPECT_EQ(all.error().message, "d.obj: every face is degenerate");
}

TEST(Mesh, BadInputIsOneLineError) {
  struct Case {
    std::string data;
    MeshFormat f;
    std::string message;
  };
  const std::string ph =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const Case cases[] = {
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", MeshFormat::kObj,
       "m: line 4: face vertex index 4 out of range (3 vertices so far)"},
      {"v 0 0 0\nv 1 nan 0\n", MeshFormat::kObj, "m: line 2: vertex 1 not finite"},
      {"v 0 0\n", MeshFormat::kObj, "m: line 1: bad vertex (v x y z [w] or v x y z r g b)"},
      {"v 0 0 0\nv 1 0 0\nf 1 2\n", MeshFormat::kObj, "m: line 3: face with fewer than 3 vertices"},
      {"v 0 0 0\n", MeshFormat::kObj, "m: no faces"},
      {ph + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", MeshFormat::kPly,
       "m: face 0: vertex index 3.000000 out of range (3 vertices)"},
      {ph + "0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n", MeshFormat::kPly,
       "m: face 0: vertex index -1.000000 out of range (3 vertices)"},
      {ph + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", MeshFormat::kPly, "m: vertex 1: not finite"},
      {ph + "0 0 0\n1 0 0\n", MeshFormat::kPly, "m: vertex 2: not a number or truncated"},
      {"ply\nformat ascii 1.0\nelement vertex 1\n", MeshFormat::kPly,
       "m: PLY header without end_header"},
      {"ply\nformat binary 1.0\nend_header\n", MeshFormat::kPly,
       "m: header line 2: unknown format 'binary'"},
      {"ply\nformat ascii 1.0\nelement vertex 99999999\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n0 0 0\n",
       MeshFormat::kPly, "m: element 'vertex' count 99999999 exceeds the file size"},
      {"nope", MeshFormat::kPly, "m: not a PLY file (no 'ply' magic)"},
  };
  for (const auto& c : cases) {
    auto m = ParseMesh(c.data, c.f, "m");
    ASSERT_FALSE(m.ok()) << c.message;
    EXPECT_EQ(m.error().message, c.message);
    EXPECT_EQ(m.error().message.find('\n'), std::string::npos);
  }
}

TEST(Mesh, ReadMeshByMagicAndExtension) {
  test::TempDir dir;
  test::WriteBytes(dir.File("quad.dat"), kAsciiQuad);
  auto m = ReadMesh(dir.File("quad.dat"));
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->faces.size(), 2u);
  test::WriteBytes(dir.File("t.OBJ"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_TRUE(ReadMesh(dir.File("t.OBJ")).ok());
  test::WriteBytes(dir.File("t.stl"), "solid x\n");
  auto bad = ReadMesh(dir.File("t.stl"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("unknown mesh format"), std::string::npos);
  EXPECT_FALSE(ReadMesh(dir.File("missing.ply")).ok());
}

}  // namespace
}  // namespace pw::io
