// Triangle meshes from PLY (ascii, binary little/big endian) and OBJ files: vertices with
// optional colours, triangle faces (polygons fan-triangulated), optional OBJ texture coordinates
// per face corner. docs/formats/mesh.md describes what is read and which errors are reported.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"
#include "core/vec.h"
#include "io/point_chunk.h"

namespace pw::io {

struct Mesh {
  std::vector<core::Vec3d> vertices;
  std::vector<Rgb16> colors;                   // one per vertex, or empty (none in the file)
  std::vector<std::array<uint32_t, 3>> faces;  // triangles, indices into vertices
  // OBJ `vt` per triangle corner (s0 t0 s1 t1 s2 t2), parallel to faces; empty unless every
  // face has them.
  std::vector<std::array<double, 6>> corner_uv;
  uint64_t polygons = 0;    // faces in the file (before fan triangulation)
  uint64_t degenerate = 0;  // triangles dropped because they repeat a vertex index
};

enum class MeshFormat { kPly, kObj };

// Reads a mesh file: PLY by its "ply" magic, otherwise OBJ by the .obj extension.
core::Result<Mesh> ReadMesh(const std::string& path);
// Parses a mesh held in memory; `name` is used in error messages.
core::Result<Mesh> ParseMesh(const std::string& data, MeshFormat format, const std::string& name);

}  // namespace pw::io
