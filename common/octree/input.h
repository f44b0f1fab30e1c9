// Inputs of oct-gen / oct-add: scan files, model directories, or in-memory chunks.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "core/result.h"
#include "io/point_chunk.h"
#include "io/reader.h"

namespace pw::octree {

// Something that can be opened (more than once: the builder may read it twice).
struct InputSpec {
  std::string name;  // used in error messages and as the scan name in the metadata
  std::function<core::Result<std::unique_ptr<io::PointReader>>()> open;
};

bool IsModelDir(const std::string& path);
// A model directory (read back node by node, every point once) or any scan file io reads.
core::Result<std::unique_ptr<io::PointReader>> OpenAnyReader(const std::string& path);
// Reads every point of a model (for convert and as an oct-add input). info().format = "model".
// With max_level >= 0, only the points of nodes at levels 0..max_level (the coarse levels a
// distant view draws); declared_points counts just those.
core::Result<std::unique_ptr<io::PointReader>> OpenModelReader(const std::string& dir,
                                                               int max_level = -1);
// A reader over an in-memory chunk (tests, generated data).
std::unique_ptr<io::PointReader> MakeChunkReader(std::string name, io::PointChunk chunk);

InputSpec FileInput(const std::string& path);
InputSpec ChunkInput(std::string name, io::PointChunk chunk);

}  // namespace pw::octree
