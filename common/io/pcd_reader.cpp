// PCD reader (ascii, binary, binary_compressed with LZF): docs/formats/pcd.md.
#include <cmath>

#include "io/source.h"

namespace pw::io {

// LZF decompression (the liblzf format PCL uses). Returns false on malformed input or when the
// output would not be exactly out_size bytes.
bool LzfDecompress(const unsigned char* in, size_t in_size, unsigned char* out, size_t out_size) {
  size_t ip = 0, op = 0;
  while (ip < in_size) {
    unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      size_t len = ctrl + 1;
      if (ip + len > in_size || op + len > out_size) return false;
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {
      size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_size) return false;
        len += in[ip++];
      }
      if (ip >= in_size) return false;
      size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (back > op || op + len > out_size) return false;
      for (size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];  // may overlap
    }
  }
  return op == out_size;
}

namespace {

// binary_compressed is one block decompressed whole at open: its uncompressed size (from the
// header) is refused beyond this (docs/formats/pcd.md).
constexpr uint64_t kMaxUncompressedBytes = uint64_t(1) << 30;

struct Field {
  std::string name;
  int size = 4;
  char type = 'F';
  int count = 1;
  size_t offset = 0;  // within a binary record (AoS) / within the first element of a column
};

enum Role { kX, kY, kZ, kI, kRgb, kNx, kNy, kNz, kNumRoles };

double Decode(const unsigned char* p, char type, int size) {
  if (type == 'F') return size == 4 ? static_cast<double>(LoadLE<float>(p)) : LoadLE<double>(p);
  if (type == 'U') {
    switch (size) {
      case 1:
        return p[0];
      case 2:
        return LoadLE<uint16_t>(p);
      case 4:
        return LoadLE<uint32_t>(p);
      default:
        return static_cast<double>(LoadLE<uint64_t>(p));
    }
  }
  switch (size) {
    case 1:
      return static_cast<int8_t>(p[0]);
    case 2:
      return LoadLE<int16_t>(p);
    case 4:
      return LoadLE<int32_t>(p);
    default:
      return static_cast<double>(LoadLE<int64_t>(p));
  }
}

class PcdReader final : public PointReader {
 public:
  explicit PcdReader(std::unique_ptr<Source> src) : src_(std::move(src)) {}

  core::Status Open() {
    PW_TRY(ParseHeader());
    if (data_ == "binary") {
      if (points_ > src_->remaining() / record_size_) {
        return src_->Fail(src_->tell(), "header declares " + std::to_string(points_) +
                                            " points of " + std::to_string(record_size_) +
                                            " bytes but only " + std::to_string(src_->remaining()) +
                                            " bytes follow");
      }
    } else if (data_ == "binary_compressed") {
      PW_TRY(Decompress());
    } else {
      tokens_ = std::make_unique<TokenStream>(*src_, line_no_);
    }
    return core::Ok();
  }

  const ScanInfo& info() const override { return info_; }
  uint64_t skipped() const override { return skipped_; }

  core::Result<size_t> Read(PointChunk& out, size_t max_points) override {
    out.clear();
    out.attributes = info_.attributes;
    if (failed_) return core::Fail(src_->name(), ": reading after an error");
    if (max_points == 0) return size_t{0};
    auto r = ReadImpl(out, max_points);
    if (!r.ok()) failed_ = true;
    return r;
  }

 private:
  core::Error HeaderFail(const std::string& what) const {
    return core::Fail(src_->name(), ": header line ", std::to_string(line_no_), ": ", what);
  }

  core::Status ParseHeader() {
    std::string line;
    std::vector<std::string_view> f;
    std::vector<std::string> fields;
    std::vector<int> sizes, counts;
    std::vector<char> types;
    bool have_width = false, have_height = false, have_points = false;
    uint64_t width = 0, height = 0;
    auto parse_u = [&](std::string_view s, uint64_t& v) {
      double d;
      if (!ParseNumber(s, d) || d < 0 || d != std::floor(d) || d > 1e15) return false;
      v = static_cast<uint64_t>(d);
      return true;
    };
    while (true) {
      PW_TRY_ASSIGN(bool more, src_->ReadLine(line, 65536));
      ++line_no_;
      if (!more) return HeaderFail("file ends inside the header (no DATA line)");
      if (line_no_ > 1000) return HeaderFail("header longer than 1000 lines");
      SplitFields(line, f);
      if (f.empty() || f[0][0] == '#') continue;
      std::string_view k = f[0];
      if (k == "VERSION") {
        if (f.size() != 2) return HeaderFail("malformed VERSION line");
        std::string_view v = f[1];
        if (v != "0.7" && v != ".7" && v != "0.6" && v != ".6" && v != "0.5" && v != ".5")
          return HeaderFail("unknown PCD version \"" + std::string(v) + "\" (known: .5, .6, .7)");
        info_.format_version = std::string(v);
      } else if (k == "FIELDS" || k == "COLUMNS") {
        for (size_t i = 1; i < f.size(); ++i) fields.emplace_back(f[i]);
      } else if (k == "SIZE" || k == "COUNT") {
        auto& dst = k == "SIZE" ? sizes : counts;
        for (size_t i = 1; i < f.size(); ++i) {
          uint64_t v;
          if (!parse_u(f[i], v) || v == 0 || v > 1 << 20)
            return HeaderFail("bad " + std::string(k) + " value");
          dst.push_back(static_cast<int>(v));
        }
      } else if (k == "TYPE") {
        for (size_t i = 1; i < f.size(); ++i) {
          if (f[i].size() != 1 || (f[i][0] != 'F' && f[i][0] != 'U' && f[i][0] != 'I'))
            return HeaderFail("bad TYPE \"" + std::string(f[i]) + "\" (expected F, U or I)");
          types.push_back(f[i][0]);
        }
      } else if (k == "WIDTH" || k == "HEIGHT" || k == "POINTS") {
        uint64_t v;
        if (f.size() != 2 || !parse_u(f[1], v))
          return HeaderFail("bad " + std::string(k) + " line");
        if (k == "WIDTH") {
          width = v;
          have_width = true;
        } else if (k == "HEIGHT") {
          height = v;
          have_height = true;
        } else {
          points_ = v;
          have_points = true;
        }
      } else if (k == "VIEWPOINT") {
        continue;  // sensor pose; PCL does not apply it to the points either
      } else if (k == "DATA") {
        if (f.size() != 2) return HeaderFail("malformed DATA line");
        data_ = std::string(f[1]);
        if (data_ != "ascii" && data_ != "binary" && data_ != "binary_compressed")
          return HeaderFail("unknown DATA encoding \"" + data_ + "\"");
        break;
      } else {
        return HeaderFail("unknown header keyword \"" + std::string(k) + "\"");
      }
    }
    if (fields.empty()) return HeaderFail("no FIELDS line before DATA");
    if (counts.empty()) counts.assign(fields.size(), 1);
    if (sizes.empty() && data_ == "ascii") sizes.assign(fields.size(), 4);
    if (types.empty() && data_ == "ascii") types.assign(fields.size(), 'F');
    if (sizes.size() != fields.size() || types.size() != fields.size() ||
        counts.size() != fields.size()) {
      return HeaderFail("FIELDS (" + std::to_string(fields.size()) + "), SIZE (" +
                        std::to_string(sizes.size()) + "), TYPE (" + std::to_string(types.size()) +
                        ") and COUNT (" + std::to_string(counts.size()) + ") disagree");
    }
    if (!have_width && !have_points) return HeaderFail("neither WIDTH nor POINTS given");
    if (!have_width) {
      width = points_;
      height = 1;
    }
    if (!have_height) height = 1;
    if (height != 0 && width > UINT64_MAX / height) return HeaderFail("WIDTH x HEIGHT overflows");
    if (!have_points) points_ = width * height;
    if (points_ != width * height) {
      return HeaderFail("POINTS " + std::to_string(points_) + " disagrees with WIDTH x HEIGHT = " +
                        std::to_string(width) + " x " + std::to_string(height));
    }
    width_ = width;
    for (int& r : role_) r = -1;
    record_size_ = 0;
    values_per_point_ = 0;
    for (size_t i = 0; i < fields.size(); ++i) {
      Field fd{fields[i], sizes[i], types[i], counts[i], record_size_};
      bool ok_size = fd.type == 'F'
                         ? (fd.size == 4 || fd.size == 8)
                         : (fd.size == 1 || fd.size == 2 || fd.size == 4 || fd.size == 8);
      if (!ok_size) {
        return HeaderFail("field \"" + fd.name + "\": size " + std::to_string(fd.size) +
                          " is invalid for type " + std::string(1, fd.type));
      }
      record_size_ += static_cast<size_t>(fd.size) * fd.count;
      values_per_point_ += fd.count;
      int role = -1;
      const std::string& n = fd.name;
      if (n == "x")
        role = kX;
      else if (n == "y")
        role = kY;
      else if (n == "z")
        role = kZ;
      else if (n == "intensity")
        role = kI;
      else if (n == "rgb" || n == "rgba")
        role = kRgb;
      else if (n == "normal_x")
        role = kNx;
      else if (n == "normal_y")
        role = kNy;
      else if (n == "normal_z")
        role = kNz;
      if (role >= 0 && role_[role] < 0) {
        if (fd.count != 1) return HeaderFail("field \"" + n + "\" must have COUNT 1");
        if (role == kRgb && fd.size != 4) return HeaderFail("field \"" + n + "\" must have SIZE 4");
        role_[role] = static_cast<int>(fields_.size());
      }
      fields_.push_back(fd);
    }
    if (role_[kX] < 0 || role_[kY] < 0 || role_[kZ] < 0) return HeaderFail("no x, y and z fields");
    info_.path = src_->name();
    info_.format = "pcd";
    if (!info_.format_version.empty()) info_.format_version += " ";
    info_.format_version += data_;
    info_.declared_points = points_;
    info_.count_known = true;
    uint32_t a = 0;
    if (role_[kI] >= 0) a |= kIntensity;
    if (role_[kRgb] >= 0) a |= kColor;
    if (role_[kNx] >= 0 && role_[kNy] >= 0 && role_[kNz] >= 0) a |= kNormal;
    if (height > 1) a |= kRowCol;
    info_.attributes = a;
    return core::Ok();
  }

  core::Status Decompress() {
    unsigned char h[8];
    uint64_t at = src_->tell();
    PW_TRY(src_->ReadExact(h, 8, "binary_compressed sizes"));
    uint32_t csize = LoadLE<uint32_t>(h), usize = LoadLE<uint32_t>(h + 4);
    if (points_ > UINT32_MAX / record_size_ ||
        static_cast<uint64_t>(usize) != points_ * record_size_) {
      return src_->Fail(at + 4, "uncompressed size " + std::to_string(usize) + " disagrees with " +
                                    std::to_string(points_) + " points of " +
                                    std::to_string(record_size_) + " bytes");
    }
    if (usize > kMaxUncompressedBytes) {
      return src_->Fail(at + 4,
                        "uncompressed size " + std::to_string(usize) +
                            " exceeds this reader's limit of 1 GiB for binary_compressed data");
    }
    if (csize > src_->remaining()) {
      return src_->Fail(at, "compressed size " + std::to_string(csize) + " exceeds the " +
                                std::to_string(src_->remaining()) +
                                " bytes left (file truncated?)");
    }
    // LZF expands at most 264 bytes per 2-byte back reference.
    if (usize > static_cast<uint64_t>(csize) * 132 + 64) {
      return src_->Fail(at, "uncompressed size " + std::to_string(usize) + " is impossible for " +
                                std::to_string(csize) + " LZF bytes");
    }
    std::vector<unsigned char> comp(csize);
    PW_TRY(src_->ReadExact(comp.data(), csize, "compressed data"));
    columns_.resize(usize);
    if (!LzfDecompress(comp.data(), csize, columns_.data(), usize))
      return src_->Fail(
          at + 8, "corrupt LZF data (does not decode to " + std::to_string(usize) + " bytes)");
    // Column start of each field.
    size_t off = 0;
    for (auto& fd : fields_) {
      fd.offset = off;
      off += static_cast<size_t>(points_) * fd.size * fd.count;
    }
    return core::Ok();
  }

  // Adds point `index` from its role values (NaN/absent ones already set).
  core::Status Emit(PointChunk& out, uint64_t index, const double* v, uint32_t rgb) {
    core::Vec3d p{v[kX], v[kY], v[kZ]};
    if (!core::IsFinite(p)) {
      ++skipped_;
      return core::Ok();
    }
    out.position.push_back(p);
    uint32_t a = info_.attributes;
    if (a & kIntensity) {
      const Field& f = fields_[role_[kI]];
      double i = v[kI];
      if (f.type == 'U')
        i /= std::ldexp(1.0, 8 * f.size) - 1;
      else if (f.type == 'I')
        i /= std::ldexp(1.0, 8 * f.size - 1) - 1;
      out.intensity.push_back(static_cast<float>(i));
    }
    if (a & kColor) {
      out.color.push_back({static_cast<uint16_t>(((rgb >> 16) & 255) * 257),
                           static_cast<uint16_t>(((rgb >> 8) & 255) * 257),
                           static_cast<uint16_t>((rgb & 255) * 257)});
    }
    if (a & kNormal) {
      out.normal.push_back(
          {static_cast<float>(v[kNx]), static_cast<float>(v[kNy]), static_cast<float>(v[kNz])});
    }
    if (a & kRowCol) {
      out.row.push_back(static_cast<int32_t>(index / width_));
      out.col.push_back(static_cast<int32_t>(index % width_));
    }
    return core::Ok();
  }

  core::Result<size_t> ReadImpl(PointChunk& out, size_t max_points) {
    double v[kNumRoles];
    out.reserve(std::min<uint64_t>(max_points, points_ - std::min(points_, done_)));
    const unsigned char* rgb_ptr = nullptr;
    // Reads until max_points valid points or the end (skipped points do not count).
    while (out.size() < max_points && done_ < points_) {
      for (double& x : v) x = 0;
      uint32_t rgb = 0;
      if (data_ == "ascii") {
        PW_TRY(AsciiPoint(v, rgb));
      } else if (data_ == "binary") {
        if (rec_pos_ == rec_len_) {
          size_t k = static_cast<size_t>(std::min<uint64_t>(points_ - done_, 1 << 15));
          rec_.resize(k * record_size_);
          PW_TRY(src_->ReadExact(rec_.data(), rec_.size(), "point " + std::to_string(done_)));
          rec_pos_ = 0;
          rec_len_ = k;
        }
        const unsigned char* r = rec_.data() + rec_pos_ * record_size_;
        for (int k = 0; k < kNumRoles; ++k) {
          if (role_[k] < 0) continue;
          const Field& f = fields_[role_[k]];
          if (k == kRgb)
            rgb_ptr = r + f.offset;
          else
            v[k] = Decode(r + f.offset, f.type, f.size);
        }
        if (rgb_ptr) rgb = LoadLE<uint32_t>(rgb_ptr);
        ++rec_pos_;
      } else {
        for (int k = 0; k < kNumRoles; ++k) {
          if (role_[k] < 0) continue;
          const Field& f = fields_[role_[k]];
          const unsigned char* p = columns_.data() + f.offset + done_ * f.size;
          if (k == kRgb)
            rgb = LoadLE<uint32_t>(p);
          else
            v[k] = Decode(p, f.type, f.size);
        }
      }
      PW_TRY(Emit(out, done_, v, rgb));
      ++done_;
    }
    return out.size();
  }

  core::Status AsciiPoint(double* v, uint32_t& rgb) {
    std::string_view tok;
    for (size_t fi = 0; fi < fields_.size(); ++fi) {
      const Field& f = fields_[fi];
      for (int c = 0; c < f.count; ++c) {
        PW_TRY_ASSIGN(bool got, tokens_->Next(tok));
        if (!got) {
          return core::Fail(src_->name(), ": line ", std::to_string(tokens_->line()), ": point ",
                            std::to_string(done_), ": file ends after ", std::to_string(done_),
                            " of ", std::to_string(points_), " declared points");
        }
        double d;
        if (!ParseNumber(tok, d)) {
          return core::Fail(src_->name(), ": line ", std::to_string(tokens_->line()), ": point ",
                            std::to_string(done_), ": field ", f.name, ": \"", std::string(tok),
                            "\" is not a number");
        }
        if (c != 0) continue;
        for (int k = 0; k < kNumRoles; ++k) {
          if (role_[k] != static_cast<int>(fi)) continue;
          if (k == kRgb) {
            // Packed colour: a float whose bits hold 0x00RRGGBB (type F) or an integer (U).
            if (f.type == 'F') {
              float fl = static_cast<float>(d);
              std::memcpy(&rgb, &fl, 4);
            } else {
              rgb = d >= 0 && d <= 4294967295.0 ? static_cast<uint32_t>(d) : 0;
            }
          } else {
            v[k] = d;
          }
        }
      }
    }
    return core::Ok();
  }

  std::unique_ptr<Source> src_;
  std::unique_ptr<TokenStream> tokens_;
  ScanInfo info_;
  std::vector<Field> fields_;
  int role_[kNumRoles];
  std::string data_;
  uint64_t points_ = 0, width_ = 1, done_ = 0, skipped_ = 0, line_no_ = 0;
  size_t record_size_ = 0, values_per_point_ = 0;
  std::vector<unsigned char> rec_, columns_;
  size_t rec_pos_ = 0, rec_len_ = 0;
  bool failed_ = false;
};

}  // namespace

core::Result<std::unique_ptr<PointReader>> OpenPcdReader(std::unique_ptr<Source> src) {
  auto r = std::make_unique<PcdReader>(std::move(src));
  PW_TRY(r->Open());
  return std::unique_ptr<PointReader>(std::move(r));
}

}  // namespace pw::io
