// Internal to pw::io: the entropy coder of LAZ (docs/formats/laz.md, "Entropy coding"): a
// range coder with adaptive bit and symbol models, the integer corrector coder that the
// LASzip items are built from, and the five-value streaming median of the POINT10 v2 deltas.
// Decoder and encoder are exact mirrors; everything here is integer arithmetic.
#pragma once

#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "core/bytes.h"

namespace pw::io::laz {

// Little-endian loads and stores of record fields (core/bytes.h).
template <class T>
inline T Ld(const uint8_t* p) {
  return core::LoadLE<T>(p);
}
template <class T>
inline void St(uint8_t* p, T v) {
  core::StoreLE(p, v);
}

constexpr uint32_t kMinLength = 0x01000000u;
constexpr uint32_t kMaxLength = 0xFFFFFFFFu;
constexpr uint32_t kBitLengthShift = 13;
constexpr uint32_t kBitMaxCount = 1u << kBitLengthShift;
constexpr uint32_t kSymLengthShift = 15;
constexpr uint32_t kSymMaxCount = 1u << kSymLengthShift;

// Adaptive binary model.
struct BitModel {
  uint32_t bit0_count = 1, bit_count = 2, bit0_prob = 1u << (kBitLengthShift - 1);
  uint32_t until_update = 4, update_cycle = 4;

  void Init() { *this = BitModel(); }
  void Update() {
    if ((bit_count += update_cycle) > kBitMaxCount) {
      bit_count = (bit_count + 1) >> 1;
      bit0_count = (bit0_count + 1) >> 1;
      if (bit0_count == bit_count) ++bit_count;
    }
    uint32_t scale = 0x80000000u / bit_count;
    bit0_prob = (bit0_count * scale) >> (31 - kBitLengthShift);
    update_cycle = (5 * update_cycle) >> 2;
    if (update_cycle > 64) update_cycle = 64;
    until_update = update_cycle;
  }
};

// Adaptive model over `symbols` symbols (2..2048). The decoding side keeps a lookup table
// for models of more than 16 symbols.
class SymbolModel {
 public:
  SymbolModel(uint32_t symbols, bool decoder) : symbols_(symbols), last_(symbols - 1) {
    if (decoder && symbols > 16) {
      // One table entry per symbol or more (rounded up to a power of two): a bucket then
      // mostly holds one or two symbols and the search after the lookup is short. The table
      // only speeds the search up; any size decodes the same symbols.
      uint32_t bits = 4;
      while (symbols > (1u << bits) && bits < 12) ++bits;
      table_size_ = 1u << bits;
      table_shift_ = kSymLengthShift - bits;
    }
    // One allocation: distribution, counts, decoder table.
    size_t table = table_size_ ? table_size_ + 2 : 0;
    mem_ = std::make_unique<uint32_t[]>(2 * size_t{symbols} + table);
    dist_ = mem_.get();
    count_ = dist_ + symbols;
    table_ = table ? count_ + symbols : nullptr;
    Init();
  }
  void Init() {
    total_ = 0;
    update_cycle_ = symbols_;
    for (uint32_t k = 0; k < symbols_; ++k) count_[k] = 1;
    Update();
    until_update_ = update_cycle_ = (symbols_ + 6) >> 1;
  }
  uint32_t symbols() const { return symbols_; }

  // Out of line: it runs once per update cycle, and inlined it would crowd the decoding loop.
  [[gnu::noinline]] void Update() {
    if ((total_ += update_cycle_) > kSymMaxCount) {
      total_ = 0;
      for (uint32_t k = 0; k < symbols_; ++k) total_ += (count_[k] = (count_[k] + 1) >> 1);
    }
    uint32_t sum = 0, s = 0;
    uint32_t scale = 0x80000000u / total_;
    if (table_size_ == 0) {
      for (uint32_t k = 0; k < symbols_; ++k) {
        dist_[k] = (scale * sum) >> (31 - kSymLengthShift);
        sum += count_[k];
      }
    } else {
      for (uint32_t k = 0; k < symbols_; ++k) {
        dist_[k] = (scale * sum) >> (31 - kSymLengthShift);
        sum += count_[k];
        uint32_t w = dist_[k] >> table_shift_;
        while (s < w) table_[++s] = k - 1;
      }
      table_[0] = 0;
      while (s <= table_size_) table_[++s] = symbols_ - 1;
    }
    update_cycle_ = (5 * update_cycle_) >> 2;
    uint32_t max_cycle = (symbols_ + 6) << 3;
    if (update_cycle_ > max_cycle) update_cycle_ = max_cycle;
    until_update_ = update_cycle_;
  }

 private:
  friend class Decoder;
  friend class Encoder;
  uint32_t symbols_, last_;
  uint32_t total_ = 0, update_cycle_ = 0, until_update_ = 0;
  uint32_t table_size_ = 0, table_shift_ = 0;
  std::unique_ptr<uint32_t[]> mem_;
  uint32_t *dist_ = nullptr, *count_ = nullptr, *table_ = nullptr;
};

// Byte input of a decoder: a memory window, optionally refilled by a callback (streaming).
// Reading past the end yields zeros and sets overrun().
class ByteIn {
 public:
  using RefillFn = size_t (*)(void* ctx, const uint8_t** data);
  void Reset(const uint8_t* p, size_t n, uint64_t offset) {
    begin_ = p_ = p;
    end_ = p + n;
    offset_ = offset;
    overrun_ = false;
  }
  void SetRefill(RefillFn fn, void* ctx) {
    refill_ = fn;
    ctx_ = ctx;
  }
  uint8_t Get() {
    if (p_ < end_) return *p_++;
    return Slow();
  }
  // Copies n bytes (zeros past the end).
  void Read(void* dst, size_t n) {
    auto* d = static_cast<uint8_t*>(dst);
    for (size_t i = 0; i < n; ++i) d[i] = Get();
  }
  bool overrun() const { return overrun_; }
  // Offset of the next byte, counted like the offsets given to Reset.
  uint64_t position() const { return offset_ + static_cast<uint64_t>(p_ - begin_); }

 private:
  [[gnu::noinline]] uint8_t Slow() {
    if (refill_ && !overrun_) {
      const uint8_t* data = nullptr;
      uint64_t pos = position();
      size_t n = refill_(ctx_, &data);
      if (n > 0) {
        Reset(data, n, pos);
        return *p_++;
      }
    }
    overrun_ = true;
    return 0;
  }
  const uint8_t *begin_ = nullptr, *p_ = nullptr, *end_ = nullptr;
  uint64_t offset_ = 0;
  bool overrun_ = false;
  RefillFn refill_ = nullptr;
  void* ctx_ = nullptr;
};

// The range decoder. Its state lives in 64-bit members although it is 32-bit arithmetic: the
// models' counters are 32-bit (and 16-bit) stores, and a member of the same type could alias
// them, which makes the compiler store and reload the state around every symbol, on the
// critical path of the decoding.
class Decoder {
 public:
  explicit Decoder(ByteIn* in = nullptr) : in_(in) {}
  void SetInput(ByteIn* in) { in_ = in; }
  void Init() {
    value_ = (uint32_t{in_->Get()} << 24) | (uint32_t{in_->Get()} << 16) |
             (uint32_t{in_->Get()} << 8) | uint32_t{in_->Get()};
    length_ = kMaxLength;
  }
  bool overrun() const { return in_->overrun(); }

  [[gnu::always_inline]] uint32_t DecodeBit(BitModel& m) {
    uint32_t value = static_cast<uint32_t>(value_), length = static_cast<uint32_t>(length_);
    uint32_t x = m.bit0_prob * (length >> kBitLengthShift);
    uint32_t sym = value >= x;
    if (sym == 0) {
      length = x;
      ++m.bit0_count;
    } else {
      value -= x;
      length -= x;
    }
    if (length < kMinLength) Renorm(value, length);
    value_ = value;
    length_ = length;
    if (--m.until_update == 0) m.Update();
    return sym;
  }

  [[gnu::always_inline]] uint32_t DecodeSymbol(SymbolModel& m) {
    uint32_t value = static_cast<uint32_t>(value_), length = static_cast<uint32_t>(length_);
    uint32_t n, sym, x, y = length;
    if (m.table_size_) {
      length >>= kSymLengthShift;
      uint32_t dv = value / length;
      uint32_t t = dv >> m.table_shift_;
      if (t > m.table_size_) t = m.table_size_;  // only on corrupt input (value >= length)
      sym = m.table_[t];
      n = m.table_[t + 1] + 1;
      // Branch-free bisection: which half the symbol lies in is data, and a mispredicted
      // branch costs more than the two selects.
      while (n > sym + 1) {
        uint32_t k = (sym + n) >> 1;
        uint32_t above = 0u - static_cast<uint32_t>(m.dist_[k] > dv);  // all ones or zero
        n = (k & above) | (n & ~above);
        sym = (sym & above) | (k & ~above);
      }
      x = m.dist_[sym] * length;
      if (sym != m.last_) y = m.dist_[sym + 1] * length;
    } else {
      x = sym = 0;
      length >>= kSymLengthShift;
      uint32_t k = (n = m.symbols_) >> 1;
      do {
        uint32_t z = length * m.dist_[k];
        uint32_t above = 0u - static_cast<uint32_t>(z > value);
        n = (k & above) | (n & ~above);
        y = (z & above) | (y & ~above);
        sym = (sym & above) | (k & ~above);
        x = (x & above) | (z & ~above);
      } while ((k = (sym + n) >> 1) != sym);
    }
    value -= x;
    length = y - x;
    if (length < kMinLength) Renorm(value, length);
    value_ = value;
    length_ = length;
    ++m.count_[sym];
    if (--m.until_update_ == 0) m.Update();
    return sym;
  }

  uint32_t ReadBits(uint32_t bits) {
    if (bits > 19) {
      uint32_t lo = ReadShort();
      uint32_t hi = ReadBits(bits - 16);
      return (hi << 16) | lo;
    }
    return ReadLow(bits);
  }
  uint32_t ReadShort() { return ReadLow(16); }
  uint32_t ReadInt() {
    uint32_t lo = ReadShort();
    uint32_t hi = ReadShort();
    return (hi << 16) | lo;
  }
  uint64_t ReadInt64() {
    uint64_t lo = ReadInt();
    uint64_t hi = ReadInt();
    return (hi << 32) | lo;
  }

 private:
  // `bits` raw bits, at most 19.
  uint32_t ReadLow(uint32_t bits) {
    uint32_t value = static_cast<uint32_t>(value_), length = static_cast<uint32_t>(length_);
    uint32_t sym = value / (length >>= bits);
    value -= length * sym;
    if (length < kMinLength) Renorm(value, length);
    value_ = value;
    length_ = length;
    return sym;
  }
  void Renorm(uint32_t& value, uint32_t& length) {
    do {
      value = (value << 8) | in_->Get();
    } while ((length <<= 8) < kMinLength);
  }
  ByteIn* in_;
  uint64_t value_ = 0, length_ = kMaxLength;
};

class Encoder {
 public:
  explicit Encoder(std::vector<uint8_t>* out) : out_(out) {}
  void Init() {
    base_ = 0;
    length_ = kMaxLength;
  }
  // Writes the final bytes (and the zero padding that keeps a decoder's reads in step).
  void Done() {
    uint32_t init_base = base_;
    bool another_byte = true;
    if (length_ > 2 * kMinLength) {
      base_ += kMinLength;
      length_ = kMinLength >> 1;
    } else {
      base_ += kMinLength >> 1;
      length_ = kMinLength >> 9;
      another_byte = false;
    }
    if (init_base > base_) Carry();
    Renorm();
    out_->push_back(0);
    out_->push_back(0);
    if (another_byte) out_->push_back(0);
  }

  void EncodeBit(BitModel& m, uint32_t bit) {
    uint32_t x = m.bit0_prob * (length_ >> kBitLengthShift);
    if (bit == 0) {
      length_ = x;
      ++m.bit0_count;
    } else {
      uint32_t init_base = base_;
      base_ += x;
      length_ -= x;
      if (init_base > base_) Carry();
    }
    if (length_ < kMinLength) Renorm();
    if (--m.until_update == 0) m.Update();
  }

  void EncodeSymbol(SymbolModel& m, uint32_t sym) {
    uint32_t x, init_base = base_;
    if (sym == m.last_) {
      x = m.dist_[sym] * (length_ >> kSymLengthShift);
      base_ += x;
      length_ -= x;
    } else {
      x = m.dist_[sym] * (length_ >>= kSymLengthShift);
      base_ += x;
      length_ = m.dist_[sym + 1] * length_ - x;
    }
    if (init_base > base_) Carry();
    if (length_ < kMinLength) Renorm();
    ++m.count_[sym];
    if (--m.until_update_ == 0) m.Update();
  }

  void WriteBits(uint32_t bits, uint32_t sym) {
    if (bits > 19) {
      WriteShort(sym & 0xFFFF);
      sym >>= 16;
      bits -= 16;
    }
    uint32_t init_base = base_;
    base_ += sym * (length_ >>= bits);
    if (init_base > base_) Carry();
    if (length_ < kMinLength) Renorm();
  }
  void WriteShort(uint32_t sym) {
    uint32_t init_base = base_;
    base_ += sym * (length_ >>= 16);
    if (init_base > base_) Carry();
    if (length_ < kMinLength) Renorm();
  }
  void WriteInt(uint32_t v) {
    WriteShort(v & 0xFFFF);
    WriteShort(v >> 16);
  }

 private:
  void Carry() {
    size_t i = out_->size();
    while (i > 0 && (*out_)[i - 1] == 0xFF) (*out_)[--i] = 0;
    if (i > 0) ++(*out_)[i - 1];
  }
  void Renorm() {
    do {
      out_->push_back(static_cast<uint8_t>(base_ >> 24));
      base_ <<= 8;
    } while ((length_ <<= 8) < kMinLength);
  }
  std::vector<uint8_t>* out_;
  uint32_t base_ = 0, length_ = kMaxLength;
};

// Integer coder: codes real - pred as a bit count k (symbol model per context) and the k-bit
// corrector (symbol model per k for the top bits_high bits, raw bits below).
class IntegerCoder {
 public:
  IntegerCoder(bool decoder, uint32_t bits = 16, uint32_t contexts = 1, uint32_t bits_high = 8,
               uint32_t range = 0);
  void Init();
  uint32_t k() const { return k_; }

  [[gnu::always_inline]] int32_t Decompress(Decoder& d, int32_t pred, uint32_t context = 0) {
    int32_t real = static_cast<int32_t>(static_cast<uint32_t>(pred) +
                                        static_cast<uint32_t>(ReadCorrector(d, bits_[context])));
    if (range_ != 0) {
      if (real < 0)
        real = static_cast<int32_t>(static_cast<uint32_t>(real) + range_);
      else if (static_cast<uint32_t>(real) >= range_)
        real = static_cast<int32_t>(static_cast<uint32_t>(real) - range_);
    }
    return real;
  }
  void Compress(Encoder& e, int32_t pred, int32_t real, uint32_t context = 0) {
    int32_t corr = static_cast<int32_t>(static_cast<uint32_t>(real) - static_cast<uint32_t>(pred));
    if (range_ != 0) {
      if (corr < min_)
        corr = static_cast<int32_t>(static_cast<uint32_t>(corr) + range_);
      else if (corr > max_)
        corr = static_cast<int32_t>(static_cast<uint32_t>(corr) - range_);
    }
    WriteCorrector(e, corr, bits_[context]);
  }

 private:
  [[gnu::always_inline]] int32_t ReadCorrector(Decoder& d, SymbolModel& mbits) {
    k_ = d.DecodeSymbol(mbits);
    if (k_ == 0) return static_cast<int32_t>(d.DecodeBit(bit0_));
    if (k_ >= 32) return min_;
    int64_t c;
    if (k_ <= bits_high_) {
      c = d.DecodeSymbol(corr_[k_ - 1]);
    } else {
      uint32_t k1 = k_ - bits_high_;
      c = d.DecodeSymbol(corr_[k_ - 1]);
      c = (c << k1) | d.ReadBits(k1);
    }
    if (c >= (int64_t{1} << (k_ - 1)))
      c += 1;
    else
      c -= (int64_t{1} << k_) - 1;
    return static_cast<int32_t>(c);
  }
  void WriteCorrector(Encoder& e, int32_t c, SymbolModel& mbits);

  uint32_t corr_bits_ = 0, range_ = 0, bits_high_ = 8, k_ = 0;
  int32_t min_ = 0, max_ = 0;
  std::vector<SymbolModel> bits_;  // per context
  BitModel bit0_;
  std::vector<SymbolModel> corr_;  // corr_[k - 1]: the corrector of k bits, k = 1..corr_bits
};

// Median of the last five values, updated in O(1) (POINT10 v2 and POINT14 v3 xy deltas).
class Median5 {
 public:
  void Init() {
    for (auto& v : v_) v = 0;
    high_ = true;
  }
  int32_t Get() const { return v_[2]; }
  void Add(int32_t v);

 private:
  int32_t v_[5] = {0, 0, 0, 0, 0};
  bool high_ = true;
};

inline uint8_t Fold(int32_t n) { return static_cast<uint8_t>(n & 0xFF); }
inline int32_t Clamp8(int32_t n) { return n < 0 ? 0 : (n > 255 ? 255 : n); }

}  // namespace pw::io::laz
