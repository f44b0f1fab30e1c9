// The LASzip item coders; the field layouts and context rules are in docs/formats/laz.md.
#include "io/laz_items.h"

#include <cmath>
#include <string>

namespace pw::io::laz {
namespace {

// Return-number contexts of POINT10 v2, indexed [number of returns][return number].
constexpr uint8_t kReturnMap[8][8] = {
    {15, 14, 13, 12, 11, 10, 9, 8},  {14, 0, 1, 3, 6, 10, 10, 9},
    {13, 1, 2, 4, 7, 11, 11, 10},    {12, 3, 4, 5, 8, 12, 12, 11},
    {11, 6, 7, 8, 9, 13, 13, 12},    {10, 10, 11, 12, 13, 14, 14, 13},
    {9, 10, 11, 12, 13, 14, 15, 14}, {8, 9, 10, 11, 12, 13, 14, 15}};
inline uint32_t ReturnLevel(uint32_t n, uint32_t r) { return n > r ? n - r : r - n; }

inline uint32_t ZeroBit0(uint32_t k) { return k & 0xFFFFFFFEu; }

// A lazily created 256-symbol model per previous byte value.
class ModelBank {
 public:
  ModelBank(size_t n, uint32_t symbols, bool decoder)
      : models_(n), symbols_(symbols), decoder_(decoder) {}
  SymbolModel& operator[](size_t i) {
    if (!models_[i]) models_[i] = std::make_unique<SymbolModel>(symbols_, decoder_);
    return *models_[i];
  }
  void Init() {
    for (auto& m : models_)
      if (m) m->Init();
  }

 private:
  std::vector<std::unique_ptr<SymbolModel>> models_;
  uint32_t symbols_;
  bool decoder_;
};

// ---- POINT10 v2 -------------------------------------------------------------------------

class Point10v2 final : public PointwiseItem {
 public:
  explicit Point10v2(bool dec)
      : changed_(64, dec),
        ic_intensity_(dec, 16, 4),
        scan_angle_{SymbolModel(256, dec), SymbolModel(256, dec)},
        ic_psid_(dec, 16),
        bit_byte_(256, 256, dec),
        classification_(256, 256, dec),
        user_data_(256, 256, dec),
        ic_dx_(dec, 32, 2),
        ic_dy_(dec, 32, 22),
        ic_z_(dec, 32, 20) {}

  void Init(const uint8_t* first) override {
    for (int i = 0; i < 16; ++i) {
      mx_[i].Init();
      my_[i].Init();
      last_intensity_[i] = 0;
      last_height_[i / 2] = 0;
    }
    changed_.Init();
    ic_intensity_.Init();
    scan_angle_[0].Init();
    scan_angle_[1].Init();
    ic_psid_.Init();
    bit_byte_.Init();
    classification_.Init();
    user_data_.Init();
    ic_dx_.Init();
    ic_dy_.Init();
    ic_z_.Init();
    std::memcpy(last_, first, 20);
    St<uint16_t>(last_ + 12, 0);
  }

  void Decode(Decoder& d, uint8_t* item) override {
    uint32_t changed = d.DecodeSymbol(changed_);
    uint32_t r, n, m, l;
    if (changed) {
      if (changed & 32) last_[14] = static_cast<uint8_t>(d.DecodeSymbol(bit_byte_[last_[14]]));
      r = last_[14] & 7;
      n = (last_[14] >> 3) & 7;
      m = kReturnMap[n][r];
      l = ReturnLevel(n, r);
      if (changed & 16) {
        auto v =
            static_cast<uint16_t>(ic_intensity_.Decompress(d, last_intensity_[m], m < 3 ? m : 3));
        last_intensity_[m] = v;
        St<uint16_t>(last_ + 12, v);
      } else {
        St<uint16_t>(last_ + 12, last_intensity_[m]);
      }
      if (changed & 8) last_[15] = static_cast<uint8_t>(d.DecodeSymbol(classification_[last_[15]]));
      if (changed & 4) {
        uint32_t v = d.DecodeSymbol(scan_angle_[(last_[14] >> 6) & 1]);
        last_[16] = Fold(static_cast<int32_t>(v + last_[16]));
      }
      if (changed & 2) last_[17] = static_cast<uint8_t>(d.DecodeSymbol(user_data_[last_[17]]));
      if (changed & 1)
        St<uint16_t>(last_ + 18,
                     static_cast<uint16_t>(ic_psid_.Decompress(d, Ld<uint16_t>(last_ + 18))));
    } else {
      r = last_[14] & 7;
      n = (last_[14] >> 3) & 7;
      m = kReturnMap[n][r];
      l = ReturnLevel(n, r);
    }
    int32_t diff = ic_dx_.Decompress(d, mx_[m].Get(), n == 1);
    St<int32_t>(last_, static_cast<int32_t>(static_cast<uint32_t>(Ld<int32_t>(last_)) + diff));
    mx_[m].Add(diff);
    uint32_t k = ic_dx_.k();
    diff = ic_dy_.Decompress(d, my_[m].Get(), (n == 1) + (k < 20 ? ZeroBit0(k) : 20));
    St<int32_t>(last_ + 4,
                static_cast<int32_t>(static_cast<uint32_t>(Ld<int32_t>(last_ + 4)) + diff));
    my_[m].Add(diff);
    k = (ic_dx_.k() + ic_dy_.k()) / 2;
    int32_t z = ic_z_.Decompress(d, last_height_[l], (n == 1) + (k < 18 ? ZeroBit0(k) : 18));
    St<int32_t>(last_ + 8, z);
    last_height_[l] = z;
    std::memcpy(item, last_, 20);
  }

  void Encode(Encoder& e, const uint8_t* item) override {
    uint32_t r = item[14] & 7, n = (item[14] >> 3) & 7;
    uint32_t m = kReturnMap[n][r], l = ReturnLevel(n, r);
    uint16_t intensity = Ld<uint16_t>(item + 12);
    uint32_t changed = ((last_[14] != item[14]) << 5) | ((last_intensity_[m] != intensity) << 4) |
                       ((last_[15] != item[15]) << 3) | ((last_[16] != item[16]) << 2) |
                       ((last_[17] != item[17]) << 1) |
                       (Ld<uint16_t>(last_ + 18) != Ld<uint16_t>(item + 18));
    e.EncodeSymbol(changed_, changed);
    if (changed & 32) e.EncodeSymbol(bit_byte_[last_[14]], item[14]);
    if (changed & 16) {
      ic_intensity_.Compress(e, last_intensity_[m], intensity, m < 3 ? m : 3);
      last_intensity_[m] = intensity;
    }
    if (changed & 8) e.EncodeSymbol(classification_[last_[15]], item[15]);
    if (changed & 4)
      e.EncodeSymbol(scan_angle_[(item[14] >> 6) & 1], Fold(int32_t{item[16]} - last_[16]));
    if (changed & 2) e.EncodeSymbol(user_data_[last_[17]], item[17]);
    if (changed & 1) ic_psid_.Compress(e, Ld<uint16_t>(last_ + 18), Ld<uint16_t>(item + 18));
    int32_t diff = static_cast<int32_t>(static_cast<uint32_t>(Ld<int32_t>(item)) -
                                        static_cast<uint32_t>(Ld<int32_t>(last_)));
    ic_dx_.Compress(e, mx_[m].Get(), diff, n == 1);
    mx_[m].Add(diff);
    uint32_t k = ic_dx_.k();
    diff = static_cast<int32_t>(static_cast<uint32_t>(Ld<int32_t>(item + 4)) -
                                static_cast<uint32_t>(Ld<int32_t>(last_ + 4)));
    ic_dy_.Compress(e, my_[m].Get(), diff, (n == 1) + (k < 20 ? ZeroBit0(k) : 20));
    my_[m].Add(diff);
    k = (ic_dx_.k() + ic_dy_.k()) / 2;
    int32_t z = Ld<int32_t>(item + 8);
    ic_z_.Compress(e, last_height_[l], z, (n == 1) + (k < 18 ? ZeroBit0(k) : 18));
    last_height_[l] = z;
    std::memcpy(last_, item, 20);
  }

 private:
  uint8_t last_[20] = {};
  uint16_t last_intensity_[16] = {};
  int32_t last_height_[8] = {};
  Median5 mx_[16], my_[16];
  SymbolModel changed_;
  IntegerCoder ic_intensity_;
  SymbolModel scan_angle_[2];
  IntegerCoder ic_psid_;
  ModelBank bit_byte_, classification_, user_data_;
  IntegerCoder ic_dx_, ic_dy_, ic_z_;
};

// ---- POINT10 v1 (decode only) -----------------------------------------------------------

class Point10v1 final : public PointwiseItem {
 public:
  explicit Point10v1(bool dec)
      : ic_dx_(dec, 32),
        ic_dy_(dec, 32, 20),
        ic_z_(dec, 32, 20),
        ic_intensity_(dec, 16),
        ic_scan_angle_(dec, 8, 2),
        ic_psid_(dec, 16),
        changed_(64, dec),
        bit_byte_(256, 256, dec),
        classification_(256, 256, dec),
        user_data_(256, 256, dec) {}

  void Init(const uint8_t* first) override {
    for (int i = 0; i < 3; ++i) last_dx_[i] = last_dy_[i] = 0;
    incr_ = 0;
    ic_dx_.Init();
    ic_dy_.Init();
    ic_z_.Init();
    ic_intensity_.Init();
    ic_scan_angle_.Init();
    ic_psid_.Init();
    changed_.Init();
    bit_byte_.Init();
    classification_.Init();
    user_data_.Init();
    std::memcpy(last_, first, 20);
  }

  static int32_t Median3(const int32_t* v) {
    if (v[0] < v[1]) {
      if (v[1] < v[2]) return v[1];
      if (v[0] < v[2]) return v[2];
      return v[0];
    }
    if (v[0] < v[2]) return v[0];
    if (v[1] < v[2]) return v[2];
    return v[1];
  }

  void Decode(Decoder& d, uint8_t* item) override {
    int32_t dx = ic_dx_.Decompress(d, Median3(last_dx_));
    St<int32_t>(last_, static_cast<int32_t>(static_cast<uint32_t>(Ld<int32_t>(last_)) + dx));
    uint32_t k = ic_dx_.k();
    int32_t dy = ic_dy_.Decompress(d, Median3(last_dy_), k < 19 ? k : 19);
    St<int32_t>(last_ + 4,
                static_cast<int32_t>(static_cast<uint32_t>(Ld<int32_t>(last_ + 4)) + dy));
    k = (k + ic_dy_.k()) / 2;
    St<int32_t>(last_ + 8, ic_z_.Decompress(d, Ld<int32_t>(last_ + 8), k < 19 ? k : 19));
    uint32_t changed = d.DecodeSymbol(changed_);
    if (changed) {
      if (changed & 32)
        St<uint16_t>(last_ + 12,
                     static_cast<uint16_t>(ic_intensity_.Decompress(d, Ld<uint16_t>(last_ + 12))));
      if (changed & 16) last_[14] = static_cast<uint8_t>(d.DecodeSymbol(bit_byte_[last_[14]]));
      if (changed & 8) last_[15] = static_cast<uint8_t>(d.DecodeSymbol(classification_[last_[15]]));
      if (changed & 4)
        last_[16] = static_cast<uint8_t>(ic_scan_angle_.Decompress(d, last_[16], k < 3));
      if (changed & 2) last_[17] = static_cast<uint8_t>(d.DecodeSymbol(user_data_[last_[17]]));
      if (changed & 1)
        St<uint16_t>(last_ + 18,
                     static_cast<uint16_t>(ic_psid_.Decompress(d, Ld<uint16_t>(last_ + 18))));
    }
    last_dx_[incr_] = dx;
    last_dy_[incr_] = dy;
    if (++incr_ > 2) incr_ = 0;
    std::memcpy(item, last_, 20);
  }
  void Encode(Encoder&, const uint8_t*) override {}

 private:
  uint8_t last_[20] = {};
  int32_t last_dx_[3] = {}, last_dy_[3] = {};
  int incr_ = 0;
  IntegerCoder ic_dx_, ic_dy_, ic_z_, ic_intensity_, ic_scan_angle_, ic_psid_;
  SymbolModel changed_;
  ModelBank bit_byte_, classification_, user_data_;
};

// ---- GPSTIME11 v2 -------------------------------------------------------------------------

constexpr int32_t kMulti = 500;
constexpr int32_t kMultiMinus = -10;
constexpr uint32_t kMultiUnchanged = kMulti - kMultiMinus + 1;  // 511
constexpr uint32_t kMultiCodeFull = kMulti - kMultiMinus + 2;   // 512
constexpr uint32_t kMultiTotal = kMulti - kMultiMinus + 6;      // 516

inline int32_t MulWrap(int32_t a, int32_t b) {
  return static_cast<int32_t>(static_cast<uint32_t>(a) * static_cast<uint32_t>(b));
}

// The four-sequence GPS time state shared by GPSTIME11 v2 and POINT14 v3.
struct GpsState {
  uint32_t last = 0, next = 0;
  int64_t time[4] = {0, 0, 0, 0};
  int32_t diff[4] = {0, 0, 0, 0};
  int32_t extreme[4] = {0, 0, 0, 0};
  void Init(int64_t first) {
    last = next = 0;
    for (int i = 0; i < 4; ++i) time[i] = diff[i] = extreme[i] = 0;
    time[0] = first;
  }
  void Extreme(int32_t d) {
    if (++extreme[last] > 3) {
      diff[last] = d;
      extreme[last] = 0;
    }
  }
  // Decodes the multiplier branch (multi read from the non-zero-difference model).
  // Returns false for "switch/full" symbols that the caller handles.
  int32_t PredictedDiff(Decoder& d, IntegerCoder& ic, uint32_t multi) {
    int32_t g;
    if (multi == 0) {
      g = ic.Decompress(d, 0, 7);
      Extreme(g);
    } else if (multi < static_cast<uint32_t>(kMulti)) {
      g = ic.Decompress(d, MulWrap(static_cast<int32_t>(multi), diff[last]), multi < 10 ? 2 : 3);
    } else if (multi == static_cast<uint32_t>(kMulti)) {
      g = ic.Decompress(d, MulWrap(kMulti, diff[last]), 4);
      Extreme(g);
    } else {
      int32_t mm = kMulti - static_cast<int32_t>(multi);
      if (mm > kMultiMinus) {
        g = ic.Decompress(d, MulWrap(mm, diff[last]), 5);
      } else {
        g = ic.Decompress(d, MulWrap(kMultiMinus, diff[last]), 6);
        Extreme(g);
      }
    }
    return g;
  }
  void Full(Decoder& d, IntegerCoder& ic) {
    next = (next + 1) & 3;
    uint64_t hi = static_cast<uint32_t>(
        ic.Decompress(d, static_cast<int32_t>(static_cast<uint64_t>(time[last]) >> 32), 8));
    time[next] = static_cast<int64_t>((hi << 32) | d.ReadInt());
    last = next;
    diff[last] = 0;
    extreme[last] = 0;
  }
};

class GpsTime11v2 final : public PointwiseItem {
 public:
  explicit GpsTime11v2(bool dec) : multi_(kMultiTotal, dec), zero_diff_(6, dec), ic_(dec, 32, 9) {}

  void Init(const uint8_t* first) override {
    s_.Init(Ld<int64_t>(first));
    multi_.Init();
    zero_diff_.Init();
    ic_.Init();
  }

  void Decode(Decoder& d, uint8_t* item) override {
    for (int hop = 0; hop < 4; ++hop) {  // a valid stream switches sequence at most once
      if (s_.diff[s_.last] == 0) {
        uint32_t multi = d.DecodeSymbol(zero_diff_);
        if (multi == 1) {
          s_.diff[s_.last] = ic_.Decompress(d, 0, 0);
          s_.time[s_.last] += s_.diff[s_.last];
          s_.extreme[s_.last] = 0;
        } else if (multi == 2) {
          s_.Full(d, ic_);
        } else if (multi > 2) {
          s_.last = (s_.last + multi - 2) & 3;
          continue;
        }
      } else {
        uint32_t multi = d.DecodeSymbol(multi_);
        if (multi == 1) {
          s_.time[s_.last] += ic_.Decompress(d, s_.diff[s_.last], 1);
          s_.extreme[s_.last] = 0;
        } else if (multi < kMultiUnchanged) {
          s_.time[s_.last] += s_.PredictedDiff(d, ic_, multi);
        } else if (multi == kMultiCodeFull) {
          s_.Full(d, ic_);
        } else if (multi > kMultiCodeFull) {
          s_.last = (s_.last + multi - kMultiCodeFull) & 3;
          continue;
        }
      }
      break;
    }
    St<int64_t>(item, s_.time[s_.last]);
  }

  void Encode(Encoder& e, const uint8_t* item) override {
    int64_t t = Ld<int64_t>(item);
    for (int hop = 0; hop < 2; ++hop) {
      int64_t d64 =
          static_cast<int64_t>(static_cast<uint64_t>(t) - static_cast<uint64_t>(s_.time[s_.last]));
      bool fits = d64 == static_cast<int32_t>(d64);
      auto d32 = static_cast<int32_t>(d64);
      if (s_.diff[s_.last] == 0) {
        if (t == s_.time[s_.last]) {
          e.EncodeSymbol(zero_diff_, 0);
          return;
        }
        if (fits) {
          e.EncodeSymbol(zero_diff_, 1);
          ic_.Compress(e, 0, d32, 0);
          s_.diff[s_.last] = d32;
          s_.extreme[s_.last] = 0;
        } else {
          uint32_t other = hop == 0 ? OtherSequence(t) : 0;
          if (other) {
            e.EncodeSymbol(zero_diff_, other + 2);
            s_.last = (s_.last + other) & 3;
            continue;
          }
          e.EncodeSymbol(zero_diff_, 2);
          Full(e, t);
        }
        s_.time[s_.last] = t;
        return;
      }
      if (t == s_.time[s_.last]) {
        e.EncodeSymbol(multi_, kMultiUnchanged);
        return;
      }
      if (fits) {
        EncodeMulti(e, d32);
      } else {
        uint32_t other = hop == 0 ? OtherSequence(t) : 0;
        if (other) {
          e.EncodeSymbol(multi_, kMultiCodeFull + other);
          s_.last = (s_.last + other) & 3;
          continue;
        }
        e.EncodeSymbol(multi_, kMultiCodeFull);
        Full(e, t);
      }
      s_.time[s_.last] = t;
      return;
    }
  }

 private:
  // 1..3 when t is within 32 bits of another sequence's last time.
  uint32_t OtherSequence(int64_t t) const {
    for (uint32_t i = 1; i < 4; ++i) {
      int64_t o = static_cast<int64_t>(static_cast<uint64_t>(t) -
                                       static_cast<uint64_t>(s_.time[(s_.last + i) & 3]));
      if (o == static_cast<int32_t>(o)) return i;
    }
    return 0;
  }
  void Full(Encoder& e, int64_t t) {
    ic_.Compress(e, static_cast<int32_t>(static_cast<uint64_t>(s_.time[s_.last]) >> 32),
                 static_cast<int32_t>(static_cast<uint64_t>(t) >> 32), 8);
    e.WriteInt(static_cast<uint32_t>(static_cast<uint64_t>(t)));
    s_.next = (s_.next + 1) & 3;
    s_.last = s_.next;
    s_.diff[s_.last] = 0;
    s_.extreme[s_.last] = 0;
  }
  void EncodeMulti(Encoder& e, int32_t d32) {
    int32_t prev = s_.diff[s_.last];
    double q = static_cast<double>(d32) / static_cast<double>(prev);
    int64_t multi = q >= 1e6 ? 1000000 : (q <= -1e6 ? -1000000 : std::llround(q));
    if (multi == 1) {
      e.EncodeSymbol(multi_, 1);
      ic_.Compress(e, prev, d32, 1);
      s_.extreme[s_.last] = 0;
    } else if (multi > 0) {
      if (multi < kMulti) {
        e.EncodeSymbol(multi_, static_cast<uint32_t>(multi));
        ic_.Compress(e, MulWrap(static_cast<int32_t>(multi), prev), d32, multi < 10 ? 2 : 3);
      } else {
        e.EncodeSymbol(multi_, kMulti);
        ic_.Compress(e, MulWrap(kMulti, prev), d32, 4);
        s_.Extreme(d32);
      }
    } else if (multi < 0) {
      if (multi > kMultiMinus) {
        e.EncodeSymbol(multi_, static_cast<uint32_t>(kMulti - multi));
        ic_.Compress(e, MulWrap(static_cast<int32_t>(multi), prev), d32, 5);
      } else {
        e.EncodeSymbol(multi_, kMulti - kMultiMinus);
        ic_.Compress(e, MulWrap(kMultiMinus, prev), d32, 6);
        s_.Extreme(d32);
      }
    } else {
      e.EncodeSymbol(multi_, 0);
      ic_.Compress(e, 0, d32, 7);
      s_.Extreme(d32);
    }
  }

  GpsState s_;
  SymbolModel multi_, zero_diff_;
  IntegerCoder ic_;
};

// ---- GPSTIME11 v1 (decode only) -----------------------------------------------------------

class GpsTime11v1 final : public PointwiseItem {
 public:
  explicit GpsTime11v1(bool dec) : multi_(512, dec), zero_diff_(3, dec), ic_(dec, 32, 6) {}
  void Init(const uint8_t* first) override {
    diff_ = 0;
    extreme_ = 0;
    multi_.Init();
    zero_diff_.Init();
    ic_.Init();
    last_ = Ld<int64_t>(first);
  }
  void Decode(Decoder& d, uint8_t* item) override {
    if (diff_ == 0) {
      uint32_t multi = d.DecodeSymbol(zero_diff_);
      if (multi == 1) {
        diff_ = ic_.Decompress(d, 0, 0);
        last_ += diff_;
      } else if (multi == 2) {
        last_ = static_cast<int64_t>(d.ReadInt64());
      }
    } else {
      uint32_t multi = d.DecodeSymbol(multi_);
      if (multi < 510) {
        int32_t g;
        if (multi == 1) {
          g = ic_.Decompress(d, diff_, 1);
          diff_ = g;
          extreme_ = 0;
        } else if (multi == 0) {
          g = ic_.Decompress(d, diff_ / 4, 2);
          if (++extreme_ > 3) {
            diff_ = g;
            extreme_ = 0;
          }
        } else if (multi < 10) {
          g = ic_.Decompress(d, MulWrap(static_cast<int32_t>(multi), diff_), 3);
        } else if (multi < 50) {
          g = ic_.Decompress(d, MulWrap(static_cast<int32_t>(multi), diff_), 4);
        } else {
          g = ic_.Decompress(d, MulWrap(static_cast<int32_t>(multi), diff_), 5);
          if (multi == 509 && ++extreme_ > 3) {
            diff_ = g;
            extreme_ = 0;
          }
        }
        last_ += g;
      } else if (multi < 511) {
        last_ = static_cast<int64_t>(d.ReadInt64());
      }
    }
    St<int64_t>(item, last_);
  }
  void Encode(Encoder&, const uint8_t*) override {}

 private:
  int64_t last_ = 0;
  int32_t diff_ = 0, extreme_ = 0;
  SymbolModel multi_, zero_diff_;
  IntegerCoder ic_;
};

// ---- RGB12 v2 (and the RGB part of RGB14/RGBNIR14 v3) -----------------------------------------

class Rgb12v2 final : public PointwiseItem {
 public:
  explicit Rgb12v2(bool dec) : m_(dec) {}
  void Init(const uint8_t* first) override {
    std::memcpy(last_, first, 6);
    m_.Init();
  }
  void Decode(Decoder& d, uint8_t* item) override {
    uint16_t out[3];
    m_.Decode(d, last_, out);
    std::memcpy(last_, out, 6);
    std::memcpy(item, out, 6);
  }
  void Encode(Encoder& e, const uint8_t* item) override {
    uint16_t c[3];
    std::memcpy(c, item, 6);
    m_.Encode(e, last_, c);
    std::memcpy(last_, c, 6);
  }

 private:
  uint16_t last_[3] = {};
  RgbModels m_;
};

class Rgb12v1 final : public PointwiseItem {
 public:
  explicit Rgb12v1(bool dec) : used_(64, dec), ic_(dec, 8, 6) {}
  void Init(const uint8_t* first) override {
    std::memcpy(last_, first, 6);
    used_.Init();
    ic_.Init();
  }
  void Decode(Decoder& d, uint8_t* item) override {
    uint32_t sym = d.DecodeSymbol(used_);
    for (int c = 0; c < 3; ++c) {
      uint32_t lo = (sym & (1u << (2 * c)))
                        ? static_cast<uint32_t>(ic_.Decompress(d, last_[c] & 255, 2 * c)) & 0xFF
                        : last_[c] & 0xFF;
      uint32_t hi =
          (sym & (1u << (2 * c + 1)))
              ? (static_cast<uint32_t>(ic_.Decompress(d, last_[c] >> 8, 2 * c + 1)) & 0xFF) << 8
              : last_[c] & 0xFF00;
      last_[c] = static_cast<uint16_t>(lo | hi);
    }
    std::memcpy(item, last_, 6);
  }
  void Encode(Encoder&, const uint8_t*) override {}

 private:
  uint16_t last_[3] = {};
  SymbolModel used_;
  IntegerCoder ic_;
};

// ---- BYTE v2 / v1 ---------------------------------------------------------------------------

class Byte_v2 final : public PointwiseItem {
 public:
  Byte_v2(size_t n, bool dec) : last_(n) {
    for (size_t i = 0; i < n; ++i) m_.emplace_back(256, dec);
  }
  void Init(const uint8_t* first) override {
    std::memcpy(last_.data(), first, last_.size());
    for (auto& m : m_) m.Init();
  }
  void Decode(Decoder& d, uint8_t* item) override {
    for (size_t i = 0; i < last_.size(); ++i)
      last_[i] = Fold(static_cast<int32_t>(last_[i] + d.DecodeSymbol(m_[i])));
    std::memcpy(item, last_.data(), last_.size());
  }
  void Encode(Encoder& e, const uint8_t* item) override {
    for (size_t i = 0; i < last_.size(); ++i)
      e.EncodeSymbol(m_[i], Fold(int32_t{item[i]} - last_[i]));
    std::memcpy(last_.data(), item, last_.size());
  }

 private:
  std::vector<uint8_t> last_;
  std::vector<SymbolModel> m_;
};

class Byte_v1 final : public PointwiseItem {
 public:
  Byte_v1(size_t n, bool dec) : last_(n), ic_(dec, 8, static_cast<uint32_t>(n)) {}
  void Init(const uint8_t* first) override {
    std::memcpy(last_.data(), first, last_.size());
    ic_.Init();
  }
  void Decode(Decoder& d, uint8_t* item) override {
    for (size_t i = 0; i < last_.size(); ++i)
      last_[i] = static_cast<uint8_t>(ic_.Decompress(d, last_[i], static_cast<uint32_t>(i)));
    std::memcpy(item, last_.data(), last_.size());
  }
  void Encode(Encoder&, const uint8_t*) override {}

 private:
  std::vector<uint8_t> last_;
  IntegerCoder ic_;
};

}  // namespace

void RgbModels::Decode(Decoder& d, const uint16_t* last, uint16_t* out) {
  uint32_t sym = d.DecodeSymbol(used);
  uint32_t v;
  if (sym & 1)
    v = Fold(static_cast<int32_t>(d.DecodeSymbol(diff[0]) + (last[0] & 255)));
  else
    v = last[0] & 0xFF;
  if (sym & 2)
    v |= uint32_t{Fold(static_cast<int32_t>(d.DecodeSymbol(diff[1]) + (last[0] >> 8)))} << 8;
  else
    v |= last[0] & 0xFF00;
  out[0] = static_cast<uint16_t>(v);
  if (sym & 64) {
    int32_t dl = static_cast<int32_t>(out[0] & 0xFF) - (last[0] & 0xFF);
    uint32_t g, b;
    if (sym & 4)
      g = Fold(static_cast<int32_t>(d.DecodeSymbol(diff[2])) + Clamp8(dl + (last[1] & 255)));
    else
      g = last[1] & 0xFF;
    if (sym & 16) {
      int32_t dd = (dl + (static_cast<int32_t>(g & 0xFF) - (last[1] & 0xFF))) / 2;
      b = Fold(static_cast<int32_t>(d.DecodeSymbol(diff[4])) + Clamp8(dd + (last[2] & 255)));
    } else {
      b = last[2] & 0xFF;
    }
    int32_t dh = static_cast<int32_t>(out[0] >> 8) - (last[0] >> 8);
    if (sym & 8)
      g |= uint32_t{Fold(static_cast<int32_t>(d.DecodeSymbol(diff[3])) +
                         Clamp8(dh + (last[1] >> 8)))}
           << 8;
    else
      g |= last[1] & 0xFF00;
    if (sym & 32) {
      int32_t dd = (dh + (static_cast<int32_t>(g >> 8) - (last[1] >> 8))) / 2;
      b |= uint32_t{Fold(static_cast<int32_t>(d.DecodeSymbol(diff[5])) +
                         Clamp8(dd + (last[2] >> 8)))}
           << 8;
    } else {
      b |= last[2] & 0xFF00;
    }
    out[1] = static_cast<uint16_t>(g);
    out[2] = static_cast<uint16_t>(b);
  } else {
    out[1] = out[0];
    out[2] = out[0];
  }
}
void RgbModels::Encode(Encoder& e, const uint16_t* last, const uint16_t* c) {
  uint32_t sym = ((last[0] & 0xFF) != (c[0] & 0xFF)) << 0;
  sym |= ((last[0] & 0xFF00) != (c[0] & 0xFF00)) << 1;
  sym |= ((last[1] & 0xFF) != (c[1] & 0xFF)) << 2;
  sym |= ((last[1] & 0xFF00) != (c[1] & 0xFF00)) << 3;
  sym |= ((last[2] & 0xFF) != (c[2] & 0xFF)) << 4;
  sym |= ((last[2] & 0xFF00) != (c[2] & 0xFF00)) << 5;
  sym |= (c[0] != c[1] || c[0] != c[2]) << 6;
  e.EncodeSymbol(used, sym);
  int32_t dl = 0, dh = 0;
  if (sym & 1) {
    dl = static_cast<int32_t>(c[0] & 0xFF) - (last[0] & 0xFF);
    e.EncodeSymbol(diff[0], Fold(dl));
  }
  if (sym & 2) {
    dh = static_cast<int32_t>(c[0] >> 8) - (last[0] >> 8);
    e.EncodeSymbol(diff[1], Fold(dh));
  }
  if (sym & 64) {
    if (sym & 4)
      e.EncodeSymbol(diff[2],
                     Fold(static_cast<int32_t>(c[1] & 0xFF) - Clamp8(dl + (last[1] & 0xFF))));
    if (sym & 16) {
      int32_t dd = (dl + static_cast<int32_t>(c[1] & 0xFF) - (last[1] & 0xFF)) / 2;
      e.EncodeSymbol(diff[4],
                     Fold(static_cast<int32_t>(c[2] & 0xFF) - Clamp8(dd + (last[2] & 0xFF))));
    }
    if (sym & 8)
      e.EncodeSymbol(diff[3], Fold(static_cast<int32_t>(c[1] >> 8) - Clamp8(dh + (last[1] >> 8))));
    if (sym & 32) {
      int32_t dd = (dh + static_cast<int32_t>(c[1] >> 8) - (last[1] >> 8)) / 2;
      e.EncodeSymbol(diff[5], Fold(static_cast<int32_t>(c[2] >> 8) - Clamp8(dd + (last[2] >> 8))));
    }
  }
}

std::string PointwiseItemProblem(const Item& it, bool encoder) {
  auto bad = [&](const std::string& why) {
    return "item type " + std::to_string(it.type) + " size " + std::to_string(it.size) +
           " version " + std::to_string(it.version) + ": " + why;
  };
  bool v1 = it.version == 1, v2 = it.version == 2;
  if (encoder && !v2) return bad("only version 2 items are written");
  switch (it.type) {
    case kPoint10:
      if (it.size != 20) return bad("POINT10 must be 20 bytes");
      return v1 || v2 ? "" : bad("POINT10 versions 1 and 2 are known");
    case kGpsTime11:
      if (it.size != 8) return bad("GPSTIME11 must be 8 bytes");
      return v1 || v2 ? "" : bad("GPSTIME11 versions 1 and 2 are known");
    case kRgb12:
      if (it.size != 6) return bad("RGB12 must be 6 bytes");
      return v1 || v2 ? "" : bad("RGB12 versions 1 and 2 are known");
    case kByte:
      if (it.size == 0) return bad("BYTE item of 0 bytes");
      return v1 || v2 ? "" : bad("BYTE versions 1 and 2 are known");
    case kWavePacket13:
      return bad("WAVEPACKET13 (waveform data) is not supported");
    default:
      return bad(
          "not a point-wise item (compressors 1 and 2 know POINT10, GPSTIME11, RGB12, BYTE)");
  }
}

std::unique_ptr<PointwiseItem> MakePointwiseItem(const Item& it, bool decoder) {
  bool v1 = it.version == 1;
  switch (it.type) {
    case kPoint10:
      if (v1) return std::make_unique<Point10v1>(decoder);
      return std::make_unique<Point10v2>(decoder);
    case kGpsTime11:
      if (v1) return std::make_unique<GpsTime11v1>(decoder);
      return std::make_unique<GpsTime11v2>(decoder);
    case kRgb12:
      if (v1) return std::make_unique<Rgb12v1>(decoder);
      return std::make_unique<Rgb12v2>(decoder);
    case kByte:
      if (v1) return std::make_unique<Byte_v1>(it.size, decoder);
      return std::make_unique<Byte_v2>(it.size, decoder);
    default:
      return nullptr;
  }
}

}  // namespace pw::io::laz
