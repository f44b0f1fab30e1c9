// Internal to pw::io: LAZ (LASzip-compressed LAS) point records, docs/formats/laz.md.
// LazDecoder turns the compressed point data of a LAZ file back into the uncompressed LAS point
// records, chunk by chunk and with bounded memory; LazRecordWriter writes LAS point records as
// LAZ (formats 0-3 with compressor 2, 6-8 with compressor 3).
#pragma once

#include <cstdint>
#include <deque>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/result.h"
#include "io/laz_items.h"
#include "io/sink.h"
#include "io/source.h"

namespace pw::io {

// The LASzip VLR (user id "laszip encoded", record id 22204).
struct LazVlr {
  uint16_t compressor = 0;  // 1 point-wise, 2 point-wise chunked, 3 layered chunked
  uint16_t coder = 0;       // 0 arithmetic
  uint8_t version_major = 0, version_minor = 0;
  uint16_t version_revision = 0;
  uint32_t options = 0;
  uint32_t chunk_size = 0;  // points per chunk; 0xFFFFFFFF: variable (from the chunk table)
  int64_t special_evlr_count = -1, special_evlr_offset = -1;
  std::vector<laz::Item> items;
};
constexpr uint32_t kLazVariableChunks = 0xFFFFFFFFu;
constexpr uint16_t kLazVlrRecordId = 22204;
constexpr const char* kLazVlrUser = "laszip encoded";

// Parses a VLR payload; `name` prefixes errors.
core::Result<LazVlr> ParseLazVlr(const uint8_t* data, size_t size, const std::string& name);
std::vector<uint8_t> SerializeLazVlr(const LazVlr& v);

struct LazLayout {
  uint64_t point_offset = 0;  // offset to point data from the LAS header
  uint64_t points = 0;        // point count from the LAS header
  uint16_t record_length = 0;
  int point_format = 0;  // without the compression bits
};

class LazDecoder {
 public:
  // `src` must be positioned at layout.point_offset and outlive the decoder.
  static core::Result<std::unique_ptr<LazDecoder>> Open(Source& src, const LazVlr& vlr,
                                                        const LazLayout& layout);
  ~LazDecoder();
  // Decodes the next n records (n * record_length bytes) into out. An error is final.
  core::Status Decode(uint8_t* out, size_t n);
  const std::vector<std::string>& warnings() const { return warnings_; }
  uint64_t chunk_count() const { return chunks_known_ ? starts_.size() : 0; }
  // Threads decoding chunks, as chosen when the decoder was opened: 1 = on the calling thread.
  int threads() const { return parallel_ ? threads_ : 1; }

  // Threads that decode the chunks of a file whose chunk table is known (compressors 2 and 3):
  // each decodes whole chunks into its own buffer, and Decode hands out their records in file
  // order, so memory stays bounded by (threads + 1) chunks. 0 (the default) = the hardware's
  // threads, at most 4; 1 = everything on the calling thread. Applies to decoders opened later.
  static void SetThreads(int n);

 private:
  LazDecoder(Source& src, const LazVlr& vlr, const LazLayout& layout);
  core::Status ReadChunkTable();
  core::Status StartChunk(uint8_t* first);
  core::Error ChunkError(const std::string& what) const;
  static size_t Refill(void* self, const uint8_t** data);
  // Parallel chunk decoding (chunk table known).
  struct Worker;
  struct ChunkOut {
    core::Status status;
    std::vector<uint8_t> records;
    uint64_t points = 0;
  };
  std::unique_ptr<Worker> MakeWorker() const;
  // `records` is a spare buffer to decode into (its old contents do not matter).
  ChunkOut DecodeChunk(Worker& w, uint64_t chunk, uint64_t first_point,
                       const std::vector<uint8_t>& bytes, std::vector<uint8_t> records) const;
  core::Error ChunkErrorAt(uint64_t chunk, uint64_t first, uint64_t points,
                           const std::string& what) const;
  void SubmitChunks();
  core::Status DecodeParallel(uint8_t* out, size_t n);

  Source& src_;
  LazVlr vlr_;
  LazLayout layout_;
  std::vector<std::string> warnings_;
  // Chunk table: file offset and point count of each chunk (when known).
  bool chunks_known_ = false;
  std::vector<uint64_t> starts_, counts_;
  uint64_t table_offset_ = 0;  // where the compressed data ends (or the file size)
  // Decoding state.
  uint64_t done_ = 0;         // records returned
  uint64_t chunk_ = 0;        // index of the current chunk
  uint64_t chunk_first_ = 0;  // index of the chunk's first point
  uint64_t chunk_left_ = 0;   // records left in the current chunk
  uint64_t chunk_points_ = 0;
  uint64_t limit_ = 0;  // ByteIn refills stop here (end of the chunk's bytes)
  bool failed_ = false;
  std::vector<uint8_t> inbuf_;
  laz::ByteIn in_;
  laz::Decoder dec_;
  std::vector<std::unique_ptr<laz::PointwiseItem>> items_;
  std::vector<size_t> item_offsets_;
  std::unique_ptr<laz::LayeredDecoder> layered_;
  std::vector<uint8_t> chunk_bytes_;
  // Parallel decoding state: chunks submitted, idle workers, the chunk being handed out.
  bool parallel_ = false;
  int threads_ = 1;
  uint64_t next_chunk_ = 0, next_first_ = 0;
  std::mutex workers_mu_;
  std::vector<std::unique_ptr<Worker>> idle_workers_;
  // Record buffers of chunks already handed out, reused (a fresh chunk-sized buffer per chunk
  // costs its page faults and clearing); guarded by workers_mu_, at most threads + 1.
  std::vector<std::vector<uint8_t>> spare_records_;
  ChunkOut ready_;
  uint64_t ready_pos_ = 0;
  std::deque<std::future<ChunkOut>> jobs_;  // last: destroyed (waited for) first
};

// Writes LAS point records compressed into a sink, from the current sink position on: formats
// 0-3 (items POINT10 [GPSTIME11] [RGB12] [BYTE] v2) with compressor 2, formats 6-8 (POINT14
// [RGB14 | RGBNIR14] [BYTE14] v3) with compressor 3. A chunk ends after chunk_size records or,
// with chunk_size = kLazVariableChunks, only at EndChunk (COPC: one chunk per node).
class LazRecordWriter {
 public:
  LazRecordWriter(Sink& sink, int point_format, uint16_t record_length, uint32_t chunk_size);
  ~LazRecordWriter();
  // Empty when the format/length pair can be written, else why not.
  static std::string Problem(int point_format, uint16_t record_length);
  LazVlr vlr() const;
  // Starts the point data (the 8-byte chunk table offset is written as a placeholder).
  core::Status Begin();
  core::Status Write(const uint8_t* records, size_t n);
  // Ends the current chunk (nothing when it is empty).
  core::Status EndChunk();
  // Flushes the last chunk and writes the chunk table.
  core::Status Finish();
  // The chunks written so far: the first starts at first_chunk_offset(), each follows the last.
  uint64_t first_chunk_offset() const { return data_start_ + 8; }
  const std::vector<uint32_t>& chunk_bytes() const { return chunk_bytes_; }
  const std::vector<uint32_t>& chunk_counts() const { return chunk_counts_; }

 private:
  core::Status FlushChunk();
  Sink& sink_;
  int fmt_;
  uint16_t record_length_;
  uint32_t chunk_size_;
  std::vector<laz::Item> items_;
  std::vector<std::unique_ptr<laz::PointwiseItem>> coders_;
  std::unique_ptr<laz::LayeredEncoder> layered_;
  std::vector<uint8_t> pending_;  // layered: the records of the current chunk
  std::vector<size_t> offsets_;
  std::vector<uint8_t> out_;
  laz::Encoder enc_;
  uint64_t data_start_ = 0;
  uint32_t in_chunk_ = 0;
  std::vector<uint32_t> chunk_bytes_, chunk_counts_;
};

// LAS or LAZ point records as stored in the file (LAZ decompressed), for tests, benchmarks
// and the LAZ writer's cross-checks.
struct LasRecordInfo {
  int point_format = 0;
  uint16_t record_length = 0;
  uint64_t points = 0;
  int version_minor = 0;
  double scale[3] = {1, 1, 1}, offset[3] = {0, 0, 0};
  bool compressed = false;
};
class LasRecordReader {
 public:
  virtual ~LasRecordReader() = default;
  virtual const LasRecordInfo& record_info() const = 0;
  virtual const ScanInfo& info() const = 0;
  // Up to max records into out (max * record_length bytes); 0 at the end.
  virtual core::Result<size_t> ReadRecords(uint8_t* out, size_t max) = 0;
};
core::Result<std::unique_ptr<LasRecordReader>> OpenLasRecordReader(std::unique_ptr<Source> src);

// One VLR record (54-byte header + payload).
std::vector<uint8_t> MakeLasVlr(const char* user_id, uint16_t record_id, const char* description,
                                const std::vector<uint8_t>& payload);
// The start of a LAZ file written by pointwall: a header of zeros (227 bytes for LAS 1.2, 375
// for LAS 1.4; filled by FillLazHeader at the end), the VLRs `before` (whole records, from
// MakeLasVlr) and the LASzip VLR. Returns the offset to the point data.
core::Result<uint32_t> WriteLazPreamble(Sink& sink, const LazVlr& vlr, uint16_t header_size = 227,
                                        const std::vector<std::vector<uint8_t>>& before = {});
// The header fields of such a file. Point formats 0-5 get a LAS 1.2 header (227 bytes), 6-10 a
// LAS 1.4 one (375 bytes, 64-bit counts, the EVLR fields).
struct LazHeader {
  int point_format = 0;
  uint16_t record_length = 0;
  uint32_t point_offset = 0, vlr_count = 1;
  uint64_t points = 0;
  double scale[3] = {1, 1, 1}, offset[3] = {0, 0, 0}, min[3] = {0, 0, 0}, max[3] = {0, 0, 0};
  uint64_t evlr_offset = 0;
  uint32_t evlr_count = 0;
  uint16_t header_size() const { return point_format >= 6 ? 375 : 227; }
};
// Writes header_size() bytes at h; bounds as min/max x, y, z.
void FillLazHeader(uint8_t* h, const LazHeader& f);
// Writes LAS point records (formats 0-3 with compressor 2, 6-8 with compressor 3) as a LAZ file
// with the given scale and offset; the header bounds are those of the records.
core::Status WriteLazFile(const std::string& path, const LasRecordInfo& info,
                          const uint8_t* records, uint64_t count, uint32_t chunk_size = 50000);

// Encodes the chunk table (version 0): chunk point counts are written only for variable chunks.
std::vector<uint8_t> EncodeLazChunkTable(const std::vector<uint32_t>& counts,
                                         const std::vector<uint32_t>& bytes, bool variable);

}  // namespace pw::io
