// LAZ decoding: the LASzip VLR, the chunk table and the chunk loop (docs/formats/laz.md).
#include <algorithm>
#include <atomic>
#include <thread>

#include "io/laz.h"
#include "io/laz_codec.h"

namespace pw::io {
namespace {

using laz::Ld;
template <class T>
void Put(std::vector<uint8_t>& out, T v) {
  size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &v, sizeof v);
}

constexpr size_t kInBuffer = 1 << 16;

std::atomic<int> g_threads{0};

int ThreadsToUse() {
  int n = g_threads.load();
  if (n > 0) return n;
  unsigned hw = std::thread::hardware_concurrency();
  return static_cast<int>(std::clamp(hw, 1u, 4u));
}

}  // namespace

void LazDecoder::SetThreads(int n) { g_threads.store(std::max(0, n)); }

// The decoding state of one thread: its own item coders (or layered decoder) and range decoder.
struct LazDecoder::Worker {
  std::vector<std::unique_ptr<laz::PointwiseItem>> items;
  std::unique_ptr<laz::LayeredDecoder> layered;
  laz::ByteIn in;
  laz::Decoder dec{&in};
};

core::Result<LazVlr> ParseLazVlr(const uint8_t* d, size_t n, const std::string& name) {
  if (n < 34)
    return core::Fail(name, ": LASzip VLR: ", std::to_string(n), " bytes, needs at least 34");
  LazVlr v;
  v.compressor = Ld<uint16_t>(d);
  v.coder = Ld<uint16_t>(d + 2);
  v.version_major = d[4];
  v.version_minor = d[5];
  v.version_revision = Ld<uint16_t>(d + 6);
  v.options = Ld<uint32_t>(d + 8);
  v.chunk_size = Ld<uint32_t>(d + 12);
  v.special_evlr_count = Ld<int64_t>(d + 16);
  v.special_evlr_offset = Ld<int64_t>(d + 24);
  uint16_t items = Ld<uint16_t>(d + 32);
  if (n < 34 + 6u * items) {
    return core::Fail(name, ": LASzip VLR: ", std::to_string(items), " items need ",
                      std::to_string(34 + 6u * items), " bytes, the VLR has ", std::to_string(n));
  }
  for (uint16_t i = 0; i < items; ++i) {
    const uint8_t* p = d + 34 + 6 * i;
    v.items.push_back({Ld<uint16_t>(p), Ld<uint16_t>(p + 2), Ld<uint16_t>(p + 4)});
  }
  return v;
}

std::vector<uint8_t> SerializeLazVlr(const LazVlr& v) {
  std::vector<uint8_t> out;
  Put(out, v.compressor);
  Put(out, v.coder);
  out.push_back(v.version_major);
  out.push_back(v.version_minor);
  Put(out, v.version_revision);
  Put(out, v.options);
  Put(out, v.chunk_size);
  Put(out, v.special_evlr_count);
  Put(out, v.special_evlr_offset);
  Put(out, static_cast<uint16_t>(v.items.size()));
  for (const auto& it : v.items) {
    Put(out, it.type);
    Put(out, it.size);
    Put(out, it.version);
  }
  return out;
}

LazDecoder::LazDecoder(Source& src, const LazVlr& vlr, const LazLayout& layout)
    : src_(src), vlr_(vlr), layout_(layout), dec_(&in_) {}

LazDecoder::~LazDecoder() {
  for (auto& j : jobs_)
    if (j.valid()) j.wait();
}

core::Result<std::unique_ptr<LazDecoder>> LazDecoder::Open(Source& src, const LazVlr& vlr,
                                                           const LazLayout& layout) {
  const std::string& name = src.name();
  auto fail = [&](const std::string& what) { return core::Fail(name, ": LASzip VLR: ", what); };
  if (vlr.coder != 0)
    return fail("coder " + std::to_string(vlr.coder) + " is unknown (0 = arithmetic)");
  if (vlr.compressor < 1 || vlr.compressor > 3) {
    return fail("compressor " + std::to_string(vlr.compressor) +
                " is unknown (1 point-wise, 2 point-wise chunked, 3 layered chunked)");
  }
  if (vlr.items.empty()) return fail("no items");
  if (vlr.compressor != 1 && vlr.chunk_size == 0) return fail("chunk size 0");
  size_t total = 0;
  for (const auto& it : vlr.items) total += it.size;
  if (total != layout.record_length) {
    return fail("the items add up to " + std::to_string(total) +
                " bytes but the point record length is " + std::to_string(layout.record_length));
  }
  bool las14 = layout.point_format >= 6;
  std::unique_ptr<LazDecoder> d(new LazDecoder(src, vlr, layout));
  if (vlr.compressor == 3) {
    if (!las14)
      return fail("compressor 3 (layered) used with point format " +
                  std::to_string(layout.point_format) + " (it is for formats 6-10)");
    std::string why = laz::LayeredDecoder::Problem(vlr.items);
    if (!why.empty()) return fail(why);
    d->layered_ = std::make_unique<laz::LayeredDecoder>(vlr.items);
  } else {
    if (las14)
      return fail("point-wise compressor used with LAS 1.4 point format " +
                  std::to_string(layout.point_format) + " (needs compressor 3)");
    if (vlr.items[0].type != laz::kPoint10) return fail("the first item must be POINT10");
    size_t off = 0;
    for (const auto& it : vlr.items) {
      std::string why = laz::PointwiseItemProblem(it, false);
      if (!why.empty()) return fail(why);
      d->items_.push_back(laz::MakePointwiseItem(it, true));
      d->item_offsets_.push_back(off);
      off += it.size;
    }
  }
  d->inbuf_.resize(kInBuffer);
  d->in_.SetRefill(&LazDecoder::Refill, d.get());
  d->table_offset_ = src.size();
  if (vlr.compressor != 1) PW_TRY(d->ReadChunkTable());
  if (!d->chunks_known_ && vlr.chunk_size == kLazVariableChunks && vlr.compressor == 2) {
    return core::Fail(name,
                      ": the chunk table is missing and the chunks have variable sizes; "
                      "the points cannot be located");
  }
  d->in_.Reset(nullptr, 0, src.tell());
  d->limit_ = d->table_offset_;
  d->threads_ = ThreadsToUse();
  d->parallel_ = d->chunks_known_ && d->threads_ > 1 && d->starts_.size() > 1;
  return d;
}

core::Status LazDecoder::ReadChunkTable() {
  const std::string& name = src_.name();
  uint8_t b[8];
  uint64_t data_start = layout_.point_offset + 8;
  PW_TRY(src_.ReadExact(b, 8, "LAZ chunk table offset"));
  int64_t off = Ld<int64_t>(b);
  auto warn = [&](const std::string& why) {
    warnings_.push_back(name + ": " + why + "; reading the chunks sequentially");
    return core::Ok();
  };
  if (off == -1) {
    // Written by a streaming writer: the offset is in the last 8 bytes of the file.
    if (src_.size() < data_start + 8) return warn("no chunk table (offset -1)");
    PW_TRY(src_.ReadAt(src_.size() - 8, b, 8, "LAZ chunk table offset"));
    off = Ld<int64_t>(b);
  }
  if (off < static_cast<int64_t>(data_start) || static_cast<uint64_t>(off) + 8 > src_.size()) {
    return warn("the chunk table offset " + std::to_string(off) + " lies outside [" +
                std::to_string(data_start) + ", file size " + std::to_string(src_.size()) +
                " - 8] (file truncated?)");
  }
  uint64_t toff = static_cast<uint64_t>(off);
  PW_TRY(src_.ReadAt(toff, b, 8, "LAZ chunk table header"));
  uint32_t version = Ld<uint32_t>(b), count = Ld<uint32_t>(b + 4);
  if (version != 0) return warn("chunk table version " + std::to_string(version) + " is unknown");
  // Each chunk holds at least one point and one byte.
  if (count > layout_.points || count > toff - data_start) {
    return core::Fail(name, ": offset ", std::to_string(toff),
                      ": corrupt chunk table: ", std::to_string(count), " chunks for ",
                      std::to_string(layout_.points), " points in ",
                      std::to_string(toff - data_start), " bytes");
  }
  bool variable = vlr_.chunk_size == kLazVariableChunks;
  if (!variable && count != (layout_.points + vlr_.chunk_size - 1) / vlr_.chunk_size) {
    return core::Fail(name, ": offset ", std::to_string(toff),
                      ": corrupt chunk table: ", std::to_string(count), " chunks, but ",
                      std::to_string(layout_.points), " points in chunks of ",
                      std::to_string(vlr_.chunk_size), " need ",
                      std::to_string((layout_.points + vlr_.chunk_size - 1) / vlr_.chunk_size));
  }
  // The entries: at most 2 integers of at most 9 coded bytes each, plus the coder's flush.
  uint64_t avail = src_.size() - toff - 8;
  size_t want = static_cast<size_t>(std::min<uint64_t>(avail, uint64_t{count} * 20 + 16));
  std::vector<uint8_t> raw(want);
  PW_TRY(src_.ReadAt(toff + 8, raw.data(), want, "LAZ chunk table"));
  laz::ByteIn in;
  in.Reset(raw.data(), raw.size(), toff + 8);
  laz::Decoder dec(&in);
  laz::IntegerCoder ic(true, 32, 2);
  ic.Init();
  if (count > 0) dec.Init();
  std::vector<uint64_t> starts(count), counts(count);
  uint64_t pos = data_start, total = 0;
  int32_t prev_bytes = 0, prev_count = 0;
  for (uint32_t i = 0; i < count; ++i) {
    int32_t c = static_cast<int32_t>(vlr_.chunk_size);
    if (variable) c = prev_count = ic.Decompress(dec, prev_count, 0);
    int32_t nb = prev_bytes = ic.Decompress(dec, prev_bytes, 1);
    if (in.overrun()) return warn("the chunk table is truncated");
    uint64_t pts = variable ? static_cast<uint32_t>(c)
                            : std::min<uint64_t>(vlr_.chunk_size, layout_.points - total);
    if (nb <= 0 || pts == 0 || static_cast<uint64_t>(nb) > toff - pos ||
        pts > layout_.points - total) {
      return core::Fail(name, ": offset ", std::to_string(toff), ": corrupt chunk table: chunk ",
                        std::to_string(i), " of ", std::to_string(count), " claims ",
                        std::to_string(static_cast<uint32_t>(c)), " points in ", std::to_string(nb),
                        " bytes at offset ", std::to_string(pos), " (", std::to_string(toff - pos),
                        " bytes and ", std::to_string(layout_.points - total), " points remain)");
    }
    starts[i] = pos;
    counts[i] = pts;
    pos += static_cast<uint64_t>(nb);
    total += pts;
  }
  if (total != layout_.points) {
    return core::Fail(name, ": offset ", std::to_string(toff), ": corrupt chunk table: its ",
                      std::to_string(count), " chunks hold ", std::to_string(total),
                      " points, the header declares ", std::to_string(layout_.points));
  }
  starts_ = std::move(starts);
  counts_ = std::move(counts);
  chunks_known_ = true;
  table_offset_ = toff;
  return core::Ok();
}

size_t LazDecoder::Refill(void* self, const uint8_t** data) {
  auto* d = static_cast<LazDecoder*>(self);
  uint64_t at = d->src_.tell();
  if (at >= d->limit_) return 0;
  size_t want = static_cast<size_t>(std::min<uint64_t>(d->inbuf_.size(), d->limit_ - at));
  size_t got = d->src_.ReadSome(d->inbuf_.data(), want);
  *data = d->inbuf_.data();
  return got;
}

core::Error LazDecoder::ChunkError(const std::string& what) const {
  std::string chunks = chunks_known_ ? " of " + std::to_string(starts_.size()) : "";
  return core::Fail(src_.name(), ": chunk ", std::to_string(chunk_), chunks, " (points ",
                    std::to_string(chunk_first_), "-",
                    std::to_string(chunk_first_ + (chunk_points_ ? chunk_points_ - 1 : 0)),
                    "): ", what);
}

core::Status LazDecoder::StartChunk(uint8_t* first) {
  uint64_t remaining = layout_.points - done_;
  chunk_first_ = done_;
  uint64_t start = in_.position();
  if (chunks_known_) {
    if (chunk_ >= starts_.size()) return ChunkError("beyond the chunk table");
    chunk_points_ = counts_[chunk_];
    start = starts_[chunk_];
    if (in_.position() > start) {
      return ChunkError("the previous chunk's data runs " + std::to_string(in_.position() - start) +
                        " bytes into this chunk at offset " + std::to_string(start) +
                        " (corrupt chunk or chunk table)");
    }
    // Refills stop at the chunk's end, so nothing past it is buffered: drop what the previous
    // chunk left unread and go to this chunk's first byte.
    limit_ = chunk_ + 1 < starts_.size() ? starts_[chunk_ + 1] : table_offset_;
    if (src_.tell() < start) PW_TRY(src_.SeekForward(start, "LAZ chunk"));
    in_.Reset(nullptr, 0, src_.tell());
  } else {
    // Sequential: the chunk starts where the previous one ended.
    chunk_points_ =
        vlr_.compressor == 1 ? remaining : std::min<uint64_t>(vlr_.chunk_size, remaining);
    limit_ = table_offset_;
  }
  size_t rl = layout_.record_length;
  if (!layered_) {
    in_.Read(first, rl);
    if (in_.overrun())
      return ChunkError("truncated at point " + std::to_string(done_) + " (its raw first record)");
    for (size_t i = 0; i < items_.size(); ++i) items_[i]->Init(first + item_offsets_[i]);
    dec_.Init();
    chunk_left_ = chunk_points_;
    return core::Ok();
  }
  // Layered: raw first record, point count, layer sizes, layers.
  uint64_t room = limit_ - start;
  size_t nl = layered_->num_layers();
  size_t head = rl + 4 + 4 * nl;
  if (room < head) {
    return ChunkError("truncated at point " + std::to_string(done_) + ": the chunk header needs " +
                      std::to_string(head) + " bytes, " + std::to_string(room) + " remain");
  }
  std::vector<uint8_t> h(head);
  PW_TRY(src_.ReadExact(h.data(), head, "LAZ chunk header"));
  std::memcpy(first, h.data(), rl);
  uint32_t n = Ld<uint32_t>(h.data() + rl);
  bool variable = vlr_.chunk_size == kLazVariableChunks;
  if (n == 0 || n > remaining || (!variable && n > vlr_.chunk_size) ||
      (chunks_known_ && n != chunk_points_)) {
    return ChunkError("the chunk says it holds " + std::to_string(n) + " points (expected " +
                      (chunks_known_
                           ? std::to_string(chunk_points_)
                           : "1-" + std::to_string(std::min<uint64_t>(
                                        remaining, variable ? remaining : vlr_.chunk_size))) +
                      ")");
  }
  chunk_points_ = n;
  uint64_t sum = 0;
  std::vector<size_t> sizes(nl);
  for (size_t i = 0; i < nl; ++i) {
    sizes[i] = Ld<uint32_t>(h.data() + rl + 4 + 4 * i);
    sum += sizes[i];
  }
  if (sum > room - head) {
    return ChunkError("truncated at point " + std::to_string(done_ + 1) + ": its layers need " +
                      std::to_string(sum) + " bytes, " + std::to_string(room - head) + " remain");
  }
  chunk_bytes_.resize(static_cast<size_t>(sum));
  PW_TRY(src_.ReadExact(chunk_bytes_.data(), chunk_bytes_.size(), "LAZ chunk layers"));
  std::vector<std::pair<const uint8_t*, size_t>> layers(nl);
  size_t o = 0;
  for (size_t i = 0; i < nl; ++i) {
    layers[i] = {chunk_bytes_.data() + o, sizes[i]};
    o += sizes[i];
  }
  layered_->BeginChunk(first, layers, start + head);
  in_.Reset(nullptr, 0, src_.tell());
  chunk_left_ = chunk_points_;
  return core::Ok();
}

core::Error LazDecoder::ChunkErrorAt(uint64_t chunk, uint64_t first, uint64_t points,
                                     const std::string& what) const {
  return core::Fail(src_.name(), ": chunk ", std::to_string(chunk), " of ",
                    std::to_string(starts_.size()), " (points ", std::to_string(first), "-",
                    std::to_string(first + (points ? points - 1 : 0)), "): ", what);
}

std::unique_ptr<LazDecoder::Worker> LazDecoder::MakeWorker() const {
  auto w = std::make_unique<Worker>();
  if (layered_) {
    w->layered = std::make_unique<laz::LayeredDecoder>(vlr_.items);
  } else {
    for (const auto& it : vlr_.items) w->items.push_back(laz::MakePointwiseItem(it, true));
  }
  return w;
}

// One chunk from its bytes in memory: what StartChunk and Decode do for it, on a worker thread.
LazDecoder::ChunkOut LazDecoder::DecodeChunk(Worker& w, uint64_t chunk, uint64_t first_point,
                                             const std::vector<uint8_t>& bytes,
                                             std::vector<uint8_t> records) const {
  ChunkOut r;
  r.records = std::move(records);
  const size_t rl = layout_.record_length;
  const uint64_t points = counts_[chunk], start = starts_[chunk];
  const uint64_t end = chunk + 1 < starts_.size() ? starts_[chunk + 1] : table_offset_;
  auto fail = [&](const std::string& what) {
    r.status = ChunkErrorAt(chunk, first_point, points, what);
    r.records.clear();
    return std::move(r);
  };
  r.records.resize(static_cast<size_t>(points) * rl);
  r.points = points;
  uint8_t* out = r.records.data();
  if (!w.layered) {
    w.in.Reset(bytes.data(), bytes.size(), start);
    w.in.Read(out, rl);
    if (w.in.overrun())
      return fail("truncated at point " + std::to_string(first_point) + " (its raw first record)");
    for (size_t i = 0; i < w.items.size(); ++i) w.items[i]->Init(out + item_offsets_[i]);
    w.dec.Init();
    for (uint64_t p = 1; p < points; ++p) {
      uint8_t* rec = out + p * rl;
      for (size_t k = 0; k < w.items.size(); ++k) w.items[k]->Decode(w.dec, rec + item_offsets_[k]);
      if (w.in.overrun()) {
        return fail("truncated at point " + std::to_string(first_point + p) +
                    " (compressed data ends at offset " + std::to_string(end) + ")");
      }
    }
    return r;
  }
  const size_t nl = w.layered->num_layers();
  const size_t head = rl + 4 + 4 * nl;
  if (bytes.size() < head) {
    return fail("truncated at point " + std::to_string(first_point) + ": the chunk header needs " +
                std::to_string(head) + " bytes, " + std::to_string(bytes.size()) + " remain");
  }
  std::memcpy(out, bytes.data(), rl);
  const uint32_t n = Ld<uint32_t>(bytes.data() + rl);
  if (n != points) {
    return fail("the chunk says it holds " + std::to_string(n) + " points (expected " +
                std::to_string(points) + ")");
  }
  uint64_t sum = 0;
  std::vector<std::pair<const uint8_t*, size_t>> layers(nl);
  for (size_t i = 0; i < nl; ++i) {
    const size_t size = Ld<uint32_t>(bytes.data() + rl + 4 + 4 * i);
    layers[i] = {bytes.data() + head + sum, size};
    sum += size;
  }
  if (sum > bytes.size() - head) {
    return fail("truncated at point " + std::to_string(first_point + 1) + ": its layers need " +
                std::to_string(sum) + " bytes, " + std::to_string(bytes.size() - head) + " remain");
  }
  w.layered->BeginChunk(out, layers, start + head);
  for (uint64_t p = 1; p < points; ++p) {
    w.layered->Decode(out + p * rl);
    if (w.layered->overrun()) {
      return fail("truncated or corrupt at point " + std::to_string(first_point + p) +
                  " (a layer ended early)");
    }
  }
  return r;
}

// Keeps `threads_` chunks in flight: reads each chunk's bytes here (sequentially, the source is
// not shared) and decodes it on a thread of its own with an idle worker.
void LazDecoder::SubmitChunks() {
  while (jobs_.size() < static_cast<size_t>(threads_) && next_chunk_ < starts_.size()) {
    const uint64_t k = next_chunk_++, first = next_first_;
    next_first_ += counts_[k];
    const uint64_t start = starts_[k];
    const uint64_t end = k + 1 < starts_.size() ? starts_[k + 1] : table_offset_;
    auto bytes = std::make_shared<std::vector<uint8_t>>(static_cast<size_t>(end - start));
    core::Status st;
    if (src_.tell() < start) st = src_.SeekForward(start, "LAZ chunk");
    if (st.ok() && src_.tell() != start) {
      st = ChunkErrorAt(k, first, counts_[k],
                        "the chunk table puts it at offset " + std::to_string(start) +
                            ", behind the previous chunk's end");
    }
    if (st.ok()) st = src_.ReadExact(bytes->data(), bytes->size(), "LAZ chunk");
    if (!st.ok()) {
      std::promise<ChunkOut> p;
      ChunkOut r;
      r.status = st;
      p.set_value(std::move(r));
      jobs_.push_back(p.get_future());
      next_chunk_ = starts_.size();  // nothing after a read error
      return;
    }
    jobs_.push_back(std::async(std::launch::async, [this, k, first, bytes] {
      std::unique_ptr<Worker> w;
      std::vector<uint8_t> records;
      {
        std::lock_guard<std::mutex> lock(workers_mu_);
        if (!idle_workers_.empty()) {
          w = std::move(idle_workers_.back());
          idle_workers_.pop_back();
        }
        if (!spare_records_.empty()) {
          records = std::move(spare_records_.back());
          spare_records_.pop_back();
        }
      }
      if (!w) w = MakeWorker();
      ChunkOut r = DecodeChunk(*w, k, first, *bytes, std::move(records));
      std::lock_guard<std::mutex> lock(workers_mu_);
      idle_workers_.push_back(std::move(w));
      return r;
    }));
  }
}

core::Status LazDecoder::DecodeParallel(uint8_t* out, size_t n) {
  const size_t rl = layout_.record_length;
  size_t copied = 0;
  while (copied < n) {
    if (done_ >= layout_.points) {
      failed_ = true;
      return core::Fail(src_.name(), ": reading past the declared ", std::to_string(layout_.points),
                        " points");
    }
    if (ready_pos_ == ready_.points) {
      SubmitChunks();
      if (jobs_.empty()) {
        failed_ = true;
        return core::Fail(src_.name(), ": no chunk left for point ", std::to_string(done_));
      }
      if (ready_.records.capacity() > 0) {
        std::lock_guard<std::mutex> lock(workers_mu_);
        spare_records_.push_back(std::move(ready_.records));
      }
      ready_ = jobs_.front().get();
      jobs_.pop_front();
      ready_pos_ = 0;
      if (!ready_.status.ok()) {
        failed_ = true;
        return ready_.status;
      }
      SubmitChunks();
    }
    const uint64_t take = std::min<uint64_t>(n - copied, ready_.points - ready_pos_);
    std::memcpy(out + copied * rl, ready_.records.data() + ready_pos_ * rl,
                static_cast<size_t>(take) * rl);
    copied += static_cast<size_t>(take);
    ready_pos_ += take;
    done_ += take;
  }
  return core::Ok();
}

core::Status LazDecoder::Decode(uint8_t* out, size_t n) {
  if (failed_) return core::Fail(src_.name(), ": reading after an error");
  if (parallel_) return DecodeParallel(out, n);
  size_t rl = layout_.record_length;
  for (size_t i = 0; i < n; ++i) {
    uint8_t* rec = out + i * rl;
    if (done_ >= layout_.points) {
      failed_ = true;
      return core::Fail(src_.name(), ": reading past the declared ", std::to_string(layout_.points),
                        " points");
    }
    if (chunk_left_ == 0) {
      auto st = StartChunk(rec);
      if (!st.ok()) {
        failed_ = true;
        return st;
      }
    } else if (layered_) {
      layered_->Decode(rec);
      if (layered_->overrun()) {
        failed_ = true;
        return ChunkError("truncated or corrupt at point " + std::to_string(done_) +
                          " (a layer ended early)");
      }
    } else {
      for (size_t k = 0; k < items_.size(); ++k) items_[k]->Decode(dec_, rec + item_offsets_[k]);
      if (in_.overrun()) {
        failed_ = true;
        return ChunkError("truncated at point " + std::to_string(done_) +
                          " (compressed data ends at offset " + std::to_string(limit_) + ")");
      }
    }
    ++done_;
    if (--chunk_left_ == 0) ++chunk_;
  }
  return core::Ok();
}

}  // namespace pw::io
