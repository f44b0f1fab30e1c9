#include "octree/input.h"

#include <algorithm>
#include <filesystem>

#include "octree/format.h"
#include "octree/model.h"

namespace pw::octree {

bool IsModelDir(const std::string& path) {
  std::error_code ec;
  return std::filesystem::is_directory(path, ec) &&
         std::filesystem::exists(std::filesystem::path(path) / kMetadataFile, ec);
}

namespace {

class ModelReader : public io::PointReader {
 public:
  ModelReader(Model m, int max_level) : model_(std::move(m)), max_level_(max_level) {
    const Metadata& md = model_.metadata();
    info_.path = model_.path();
    info_.format = "model";
    info_.format_version = std::to_string(md.version);
    info_.declared_points = md.total_points;
    info_.count_known = true;
    info_.declared_bounds = md.bounds;
    info_.attributes = md.attributes;
    info_.scans = md.scans;
    if (max_level_ >= 0) {
      info_.declared_points = 0;
      for (const auto& n : model_.nodes())
        if (n.key.level <= max_level_) info_.declared_points += n.point_count;
    }
  }
  const io::ScanInfo& info() const override { return info_; }
  core::Result<size_t> Read(io::PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    while (out.size() < max_points) {
      if (pos_ >= cur_.size()) {
        if (node_ >= model_.nodes().size()) break;
        if (max_level_ >= 0 && model_.nodes()[node_].key.level > max_level_) {
          ++node_;  // file order is level first: all that follow are deeper too
          continue;
        }
        // A node in pieces of whole blocks (a leaf at the depth cap may exceed memory);
        // models without block checksums (versions 1-2) can only be verified whole.
        const Node& n = model_.nodes()[node_];
        const uint32_t B = model_.metadata().block_records;
        const uint64_t piece = B == 0 ? n.point_count : (kPiece + B - 1) / B * B;
        PW_TRY_ASSIGN(cur_, model_.ReadNodeExactRange(node_, offset_, piece));
        offset_ += std::max<uint64_t>(cur_.size(), 1);
        if (offset_ >= n.point_count) {
          ++node_;
          offset_ = 0;
        }
        pos_ = 0;
        continue;
      }
      size_t take = std::min(max_points - out.size(), cur_.size() - pos_);
      for (size_t k = 0; k < take; ++k) out.append_from(cur_, pos_ + k);
      pos_ += take;
    }
    return out.size();
  }

 private:
  Model model_;
  int max_level_ = -1;
  io::ScanInfo info_;
  static constexpr uint64_t kPiece = 65536;  // points read from a node at a time
  io::PointChunk cur_;
  size_t node_ = 0, pos_ = 0;
  uint64_t offset_ = 0;  // points of nodes()[node_] read so far
};

class ChunkReader : public io::PointReader {
 public:
  ChunkReader(std::string name, io::PointChunk c) : chunk_(std::move(c)) {
    info_.path = std::move(name);
    info_.format = "memory";
    info_.declared_points = chunk_.size();
    info_.count_known = true;
    info_.attributes = chunk_.attributes;
  }
  const io::ScanInfo& info() const override { return info_; }
  core::Result<size_t> Read(io::PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    size_t take = std::min(max_points, chunk_.size() - pos_);
    out.reserve(take);
    for (size_t k = 0; k < take; ++k) out.append_from(chunk_, pos_ + k);
    pos_ += take;
    return take;
  }

 private:
  io::PointChunk chunk_;
  io::ScanInfo info_;
  size_t pos_ = 0;
};

}  // namespace

core::Result<std::unique_ptr<io::PointReader>> OpenModelReader(const std::string& dir,
                                                               int max_level) {
  PW_TRY_ASSIGN(Model m, Model::Open(dir));
  return std::unique_ptr<io::PointReader>(new ModelReader(std::move(m), max_level));
}

core::Result<std::unique_ptr<io::PointReader>> OpenAnyReader(const std::string& path) {
  if (IsModelDir(path)) return OpenModelReader(path);
  return io::OpenPointReader(path);
}

std::unique_ptr<io::PointReader> MakeChunkReader(std::string name, io::PointChunk chunk) {
  return std::make_unique<ChunkReader>(std::move(name), std::move(chunk));
}

InputSpec FileInput(const std::string& path) {
  return InputSpec{path, [path] { return OpenAnyReader(path); }};
}

InputSpec ChunkInput(std::string name, io::PointChunk chunk) {
  auto shared = std::make_shared<io::PointChunk>(std::move(chunk));
  return InputSpec{name, [name, shared]() -> core::Result<std::unique_ptr<io::PointReader>> {
                     return MakeChunkReader(name, *shared);
                   }};
}

}  // namespace pw::octree
