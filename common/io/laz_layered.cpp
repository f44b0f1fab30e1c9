// The layered LAS 1.4 decoder and encoder of compressor 3: POINT14 v3, RGB14 v3, RGBNIR14 v3,
// BYTE14 v3 (docs/formats/laz.md, "Layered items").
#include <array>
#include <string>

#include "io/laz_items.h"

namespace pw::io::laz {
namespace {

// Return-number contexts of POINT14 v3, indexed [number of returns][return number]: 0 single,
// 1/2 first/last of two, 3/4/5 first/intermediate/last of three or more (the table is
// symmetric; combinations with r = 0 or r > n only occur in malformed files).
constexpr uint8_t kMap6[16][16] = {{0, 1, 2, 3, 4, 5, 3, 4, 4, 5, 5, 5, 5, 5, 5, 5},
                                   {1, 0, 1, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3},
                                   {2, 1, 2, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
                                   {3, 3, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
                                   {4, 3, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
                                   {5, 3, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
                                   {3, 3, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4},
                                   {4, 3, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4},
                                   {4, 3, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4},
                                   {5, 3, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4},
                                   {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4},
                                   {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4},
                                   {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4},
                                   {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4},
                                   {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4},
                                   {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5}};
inline uint32_t Level8(uint32_t n, uint32_t r) {
  uint32_t d = n > r ? n - r : r - n;
  return d < 7 ? d : 7;
}
inline uint32_t ZeroBit0(uint32_t k) { return k & 0xFFFFFFFEu; }

constexpr int32_t kMulti = 500;
constexpr int32_t kMultiMinus = -10;
// Version 3 has no "unchanged" code (the XY layer says whether the time changed).
constexpr uint32_t kMultiCodeFull = kMulti - kMultiMinus + 1;  // 511
constexpr uint32_t kMultiTotal = kMulti - kMultiMinus + 5;     // 515

inline int32_t MulWrap(int32_t a, int32_t b) {
  return static_cast<int32_t>(static_cast<uint32_t>(a) * static_cast<uint32_t>(b));
}

// The fields of a LAS 1.4 point record that the coder tracks.
struct P14 {
  int32_t x = 0, y = 0, z = 0;
  uint16_t intensity = 0;
  uint8_t ret = 0, nret = 0, class_flags = 0, channel = 0, scan_dir = 0, edge = 0;
  uint8_t classification = 0, user_data = 0;
  int16_t scan_angle = 0;
  uint16_t psid = 0;
  int64_t gps = 0;  // the bits of the double
  bool gps_change = false;

  void FromRaw(const uint8_t* p) {
    x = Ld<int32_t>(p);
    y = Ld<int32_t>(p + 4);
    z = Ld<int32_t>(p + 8);
    intensity = Ld<uint16_t>(p + 12);
    ret = p[14] & 15;
    nret = p[14] >> 4;
    class_flags = p[15] & 15;
    channel = (p[15] >> 4) & 3;
    scan_dir = (p[15] >> 6) & 1;
    edge = p[15] >> 7;
    classification = p[16];
    user_data = p[17];
    scan_angle = Ld<int16_t>(p + 18);
    psid = Ld<uint16_t>(p + 20);
    gps = Ld<int64_t>(p + 22);
  }
  void ToRaw(uint8_t* p) const {
    St(p, x);
    St(p + 4, y);
    St(p + 8, z);
    St(p + 12, intensity);
    p[14] = static_cast<uint8_t>(ret | (nret << 4));
    p[15] = static_cast<uint8_t>(class_flags | (channel << 4) | (scan_dir << 6) | (edge << 7));
    p[16] = classification;
    p[17] = user_data;
    St(p + 18, scan_angle);
    St(p + 20, psid);
    St(p + 22, gps);
  }
};

enum Layer { kXY, kZ, kClass, kFlags, kIntensity, kScanAngle, kUserData, kPointSource, kGps };

class Lazy {
 public:
  Lazy(size_t n, uint32_t symbols, bool dec) : m_(n), symbols_(symbols), dec_(dec) {}
  SymbolModel& operator[](size_t i) {
    if (!m_[i]) m_[i] = std::make_unique<SymbolModel>(symbols_, dec_);
    return *m_[i];
  }
  void Init() {
    for (auto& m : m_)
      if (m) m->Init();
  }

 private:
  std::vector<std::unique_ptr<SymbolModel>> m_;
  uint32_t symbols_;
  bool dec_;
};

// Models and state of one scanner channel.
struct Context {
  Context(size_t nbytes, bool dec)
      : changed{SymbolModel(128, dec), SymbolModel(128, dec), SymbolModel(128, dec),
                SymbolModel(128, dec), SymbolModel(128, dec), SymbolModel(128, dec),
                SymbolModel(128, dec), SymbolModel(128, dec)},
        scanner_channel(3, dec),
        number_of_returns(16, 16, dec),
        return_number(16, 16, dec),
        return_number_gps_same(13, dec),
        ic_dx(dec, 32, 2),
        ic_dy(dec, 32, 22),
        ic_z(dec, 32, 20),
        classification(64, 256, dec),
        flags(64, 64, dec),
        user_data(64, 256, dec),
        ic_intensity(dec, 16, 4),
        ic_scan_angle(dec, 16, 2),
        ic_psid(dec, 16),
        gps_multi(kMultiTotal, dec),
        gps_zero(5, dec),
        ic_gps(dec, 32, 9),
        rgb(dec),
        nir_used(4, dec),
        nir_diff{SymbolModel(256, dec), SymbolModel(256, dec)},
        last_bytes(nbytes) {
    for (size_t i = 0; i < nbytes; ++i) bytes.emplace_back(256, dec);
  }

  void Init(const P14& p, const uint16_t* rgbn, const uint8_t* extra) {
    for (auto& m : changed) m.Init();
    scanner_channel.Init();
    number_of_returns.Init();
    return_number.Init();
    return_number_gps_same.Init();
    ic_dx.Init();
    ic_dy.Init();
    for (int i = 0; i < 12; ++i) {
      mx[i].Init();
      my[i].Init();
    }
    ic_z.Init();
    for (auto& z : last_z) z = p.z;
    classification.Init();
    flags.Init();
    user_data.Init();
    ic_intensity.Init();
    for (auto& v : last_intensity) v = p.intensity;
    ic_scan_angle.Init();
    ic_psid.Init();
    gps_multi.Init();
    gps_zero.Init();
    ic_gps.Init();
    g_last = g_next = 0;
    for (int i = 0; i < 4; ++i) g_time[i] = g_diff[i] = g_extreme[i] = 0;
    g_time[0] = p.gps;
    last = p;
    last.gps_change = false;
    rgb.Init();
    nir_used.Init();
    nir_diff[0].Init();
    nir_diff[1].Init();
    std::memcpy(last_rgb, rgbn, sizeof last_rgb);
    for (auto& m : bytes) m.Init();
    if (!last_bytes.empty()) std::memcpy(last_bytes.data(), extra, last_bytes.size());
    unused = false;
  }

  bool unused = true;
  P14 last;
  SymbolModel changed[8];
  SymbolModel scanner_channel;
  Lazy number_of_returns, return_number;
  SymbolModel return_number_gps_same;
  IntegerCoder ic_dx, ic_dy, ic_z;
  Median5 mx[12], my[12];
  int32_t last_z[8] = {};
  Lazy classification, flags, user_data;
  IntegerCoder ic_intensity;
  uint16_t last_intensity[8] = {};
  IntegerCoder ic_scan_angle, ic_psid;
  SymbolModel gps_multi, gps_zero;
  IntegerCoder ic_gps;
  uint32_t g_last = 0, g_next = 0;
  int64_t g_time[4] = {};
  int32_t g_diff[4] = {}, g_extreme[4] = {};
  RgbModels rgb;
  SymbolModel nir_used;
  SymbolModel nir_diff[2];
  uint16_t last_rgb[4] = {};
  std::vector<SymbolModel> bytes;
  std::vector<uint8_t> last_bytes;
};

}  // namespace

struct LayeredDecoder::Impl {
  int rgb_layers = 0;  // 0, 1 (RGB14) or 2 (RGBNIR14)
  size_t rgb_off = 0, bytes_off = 0, nbytes = 0, record = 0;
  std::vector<ByteIn> in;
  std::vector<Decoder> dec;
  std::vector<bool> changed;
  std::vector<std::unique_ptr<Context>> ctx;
  uint32_t cur = 0;

  Context& Ensure(uint32_t c) {
    if (!ctx[c]) ctx[c] = std::make_unique<Context>(nbytes, true);
    return *ctx[c];
  }

  void DecodeGps(Context& c) {
    Decoder& d = dec[kGps];
    for (int hop = 0; hop < 4; ++hop) {
      uint32_t& last = c.g_last;
      if (c.g_diff[last] == 0) {
        uint32_t multi = d.DecodeSymbol(c.gps_zero);
        if (multi == 0) {
          c.g_diff[last] = c.ic_gps.Decompress(d, 0, 0);
          c.g_time[last] += c.g_diff[last];
          c.g_extreme[last] = 0;
        } else if (multi == 1) {
          Full(c, d);
        } else {
          last = (last + multi - 1) & 3;
          continue;
        }
      } else {
        uint32_t multi = d.DecodeSymbol(c.gps_multi);
        if (multi == 1) {
          c.g_time[last] += c.ic_gps.Decompress(d, c.g_diff[last], 1);
          c.g_extreme[last] = 0;
        } else if (multi < kMultiCodeFull) {
          int32_t g;
          auto extreme = [&](int32_t v) {
            if (++c.g_extreme[last] > 3) {
              c.g_diff[last] = v;
              c.g_extreme[last] = 0;
            }
          };
          if (multi == 0) {
            g = c.ic_gps.Decompress(d, 0, 7);
            extreme(g);
          } else if (multi < static_cast<uint32_t>(kMulti)) {
            g = c.ic_gps.Decompress(d, MulWrap(static_cast<int32_t>(multi), c.g_diff[last]),
                                    multi < 10 ? 2 : 3);
          } else if (multi == static_cast<uint32_t>(kMulti)) {
            g = c.ic_gps.Decompress(d, MulWrap(kMulti, c.g_diff[last]), 4);
            extreme(g);
          } else {
            int32_t mm = kMulti - static_cast<int32_t>(multi);
            if (mm > kMultiMinus) {
              g = c.ic_gps.Decompress(d, MulWrap(mm, c.g_diff[last]), 5);
            } else {
              g = c.ic_gps.Decompress(d, MulWrap(kMultiMinus, c.g_diff[last]), 6);
              extreme(g);
            }
          }
          c.g_time[last] += g;
        } else if (multi == kMultiCodeFull) {
          Full(c, d);
        } else {
          last = (last + multi - kMultiCodeFull) & 3;
          continue;
        }
      }
      break;
    }
  }
  void Full(Context& c, Decoder& d) {
    c.g_next = (c.g_next + 1) & 3;
    uint64_t hi = static_cast<uint32_t>(c.ic_gps.Decompress(
        d, static_cast<int32_t>(static_cast<uint64_t>(c.g_time[c.g_last]) >> 32), 8));
    c.g_time[c.g_next] = static_cast<int64_t>((hi << 32) | d.ReadInt());
    c.g_last = c.g_next;
    c.g_diff[c.g_last] = 0;
    c.g_extreme[c.g_last] = 0;
  }

  void Decode(uint8_t* rec) {
    Context* c = ctx[cur].get();
    Decoder& dxy = dec[kXY];
    const P14& lp = c->last;
    uint32_t lpr = (lp.ret == 1 ? 1 : 0) + (lp.ret >= lp.nret ? 2 : 0) + (lp.gps_change ? 4 : 0);
    uint32_t changed_values = dxy.DecodeSymbol(c->changed[lpr]);
    if (changed_values & (1 << 6)) {
      uint32_t diff = dxy.DecodeSymbol(c->scanner_channel);
      uint32_t ch = (cur + diff + 1) % 4;
      Context& n = Ensure(ch);
      if (n.unused) n.Init(c->last, c->last_rgb, c->last_bytes.data());
      cur = ch;
      c = &n;
      c->last.channel = static_cast<uint8_t>(ch);
    }
    P14& p = c->last;
    bool psid_change = changed_values & (1 << 5);
    bool gps_change = changed_values & (1 << 4);
    bool angle_change = changed_values & (1 << 3);
    uint32_t last_n = p.nret, last_r = p.ret;
    uint32_t n = last_n;
    if (changed_values & (1 << 2)) {
      n = dxy.DecodeSymbol(c->number_of_returns[last_n]);
      p.nret = static_cast<uint8_t>(n);
    }
    uint32_t r;
    switch (changed_values & 3) {
      case 0:
        r = last_r;
        break;
      case 1:
        r = (last_r + 1) % 16;
        break;
      case 2:
        r = (last_r + 15) % 16;
        break;
      default:
        if (gps_change)
          r = dxy.DecodeSymbol(c->return_number[last_r]);
        else
          r = (last_r + dxy.DecodeSymbol(c->return_number_gps_same) + 2) % 16;
        break;
    }
    p.ret = static_cast<uint8_t>(r);
    uint32_t m = kMap6[n][r];
    uint32_t l = Level8(n, r);
    uint32_t cpr = (r == 1 ? 2 : 0) + (r >= n ? 1 : 0);
    uint32_t g = gps_change ? 1 : 0;

    int32_t diff = c->ic_dx.Decompress(dxy, c->mx[(m << 1) | g].Get(), n == 1);
    p.x = static_cast<int32_t>(static_cast<uint32_t>(p.x) + static_cast<uint32_t>(diff));
    c->mx[(m << 1) | g].Add(diff);
    uint32_t k = c->ic_dx.k();
    diff =
        c->ic_dy.Decompress(dxy, c->my[(m << 1) | g].Get(), (n == 1) + (k < 20 ? ZeroBit0(k) : 20));
    p.y = static_cast<int32_t>(static_cast<uint32_t>(p.y) + static_cast<uint32_t>(diff));
    c->my[(m << 1) | g].Add(diff);

    if (changed[kZ]) {
      k = (c->ic_dx.k() + c->ic_dy.k()) / 2;
      p.z = c->ic_z.Decompress(dec[kZ], c->last_z[l], (n == 1) + (k < 18 ? ZeroBit0(k) : 18));
      c->last_z[l] = p.z;
    }
    if (changed[kClass]) {
      uint32_t ccc = ((p.classification & 0x1F) << 1) + (cpr == 3 ? 1 : 0);
      p.classification = static_cast<uint8_t>(dec[kClass].DecodeSymbol(c->classification[ccc]));
    }
    if (changed[kFlags]) {
      uint32_t lf = (p.edge << 5) | (p.scan_dir << 4) | p.class_flags;
      uint32_t f = dec[kFlags].DecodeSymbol(c->flags[lf]);
      p.edge = (f >> 5) & 1;
      p.scan_dir = (f >> 4) & 1;
      p.class_flags = f & 15;
    }
    if (changed[kIntensity]) {
      uint32_t idx = (cpr << 1) | g;
      auto v = static_cast<uint16_t>(
          c->ic_intensity.Decompress(dec[kIntensity], c->last_intensity[idx], cpr));
      c->last_intensity[idx] = v;
      p.intensity = v;
    }
    if (changed[kScanAngle] && angle_change)
      p.scan_angle =
          static_cast<int16_t>(c->ic_scan_angle.Decompress(dec[kScanAngle], p.scan_angle, g));
    if (changed[kUserData])
      p.user_data =
          static_cast<uint8_t>(dec[kUserData].DecodeSymbol(c->user_data[p.user_data / 4]));
    if (changed[kPointSource] && psid_change)
      p.psid = static_cast<uint16_t>(c->ic_psid.Decompress(dec[kPointSource], p.psid));
    if (changed[kGps] && gps_change) {
      DecodeGps(*c);
      p.gps = c->g_time[c->g_last];
    }
    p.ToRaw(rec);
    p.gps_change = gps_change;

    if (rgb_layers) {
      size_t L = 9;
      if (changed[L]) {
        uint16_t out[3];
        c->rgb.Decode(dec[L], c->last_rgb, out);
        std::memcpy(c->last_rgb, out, 6);
      }
      if (rgb_layers == 2 && changed[L + 1]) {
        Decoder& d = dec[L + 1];
        uint16_t last = c->last_rgb[3];
        uint32_t sym = d.DecodeSymbol(c->nir_used);
        uint32_t v = (sym & 1)
                         ? Fold(static_cast<int32_t>(d.DecodeSymbol(c->nir_diff[0]) + (last & 255)))
                         : last & 0xFF;
        v |=
            (sym & 2)
                ? uint32_t{Fold(static_cast<int32_t>(d.DecodeSymbol(c->nir_diff[1]) + (last >> 8)))}
                      << 8
                : last & 0xFF00;
        c->last_rgb[3] = static_cast<uint16_t>(v);
      }
      std::memcpy(rec + rgb_off, c->last_rgb, rgb_layers == 2 ? 8 : 6);
    }
    size_t B = 9 + static_cast<size_t>(rgb_layers);
    for (size_t i = 0; i < nbytes; ++i) {
      if (changed[B + i])
        c->last_bytes[i] =
            Fold(static_cast<int32_t>(c->last_bytes[i] + dec[B + i].DecodeSymbol(c->bytes[i])));
      rec[bytes_off + i] = c->last_bytes[i];
    }
  }
};

struct LayeredEncoder::Impl {
  int rgb_layers = 0;
  size_t rgb_off = 0, bytes_off = 0, nbytes = 0, record = 0, layers = 0;
  std::vector<std::vector<uint8_t>> buf;
  std::vector<Encoder> enc;
  std::vector<bool> changed;
  std::vector<std::unique_ptr<Context>> ctx;
  uint32_t cur = 0;

  Context& Ensure(uint32_t c) {
    if (!ctx[c]) ctx[c] = std::make_unique<Context>(nbytes, false);
    return *ctx[c];
  }

  // Starts a new time sequence with t (the mirror of the decoder's Full).
  void Full(Context& c, Encoder& e, int64_t t) {
    auto hi = [](int64_t v) {
      return static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(v) >> 32));
    };
    c.ic_gps.Compress(e, hi(c.g_time[c.g_last]), hi(t), 8);
    e.WriteInt(static_cast<uint32_t>(static_cast<uint64_t>(t)));
    c.g_next = (c.g_next + 1) & 3;
    c.g_last = c.g_next;
    c.g_time[c.g_last] = t;
    c.g_diff[c.g_last] = 0;
    c.g_extreme[c.g_last] = 0;
  }

  void EncodeGps(Context& c, int64_t t) {
    Encoder& e = enc[kGps];
    auto diff_to = [&](uint32_t seq, int32_t* d) {
      auto d64 =
          static_cast<int64_t>(static_cast<uint64_t>(t) - static_cast<uint64_t>(c.g_time[seq]));
      *d = static_cast<int32_t>(d64);
      return d64 == *d;
    };
    auto other = [&](int32_t* d) -> uint32_t {
      for (uint32_t i = 1; i < 4; ++i)
        if (diff_to((c.g_last + i) & 3, d)) return i;
      return 0;
    };
    for (int hop = 0; hop < 4; ++hop) {
      uint32_t& last = c.g_last;
      int32_t d = 0;
      bool fits = diff_to(last, &d);
      if (c.g_diff[last] == 0) {
        if (fits) {
          e.EncodeSymbol(c.gps_zero, 0);
          c.ic_gps.Compress(e, 0, d, 0);
          c.g_diff[last] = d;
          c.g_extreme[last] = 0;
          c.g_time[last] = t;
          return;
        }
        int32_t od = 0;
        if (uint32_t i = other(&od); i && hop < 3) {
          e.EncodeSymbol(c.gps_zero, i + 1);
          last = (last + i) & 3;
          continue;
        }
        e.EncodeSymbol(c.gps_zero, 1);
        Full(c, e, t);
        return;
      }
      if (fits) {
        double q = static_cast<double>(d) / static_cast<double>(c.g_diff[last]);
        q = q >= 0 ? q + 0.5 : q - 0.5;
        q = q > 1e6 ? 1e6 : (q < -1e6 ? -1e6 : q);
        auto multi = static_cast<int32_t>(q);
        auto extreme = [&] {
          if (++c.g_extreme[last] > 3) {
            c.g_diff[last] = d;
            c.g_extreme[last] = 0;
          }
        };
        int32_t gd = c.g_diff[last];
        if (multi == 1) {
          e.EncodeSymbol(c.gps_multi, 1);
          c.ic_gps.Compress(e, gd, d, 1);
          c.g_extreme[last] = 0;
        } else if (multi > 0 && multi < kMulti) {
          e.EncodeSymbol(c.gps_multi, static_cast<uint32_t>(multi));
          c.ic_gps.Compress(e, MulWrap(multi, gd), d, multi < 10 ? 2 : 3);
        } else if (multi >= kMulti) {
          e.EncodeSymbol(c.gps_multi, static_cast<uint32_t>(kMulti));
          c.ic_gps.Compress(e, MulWrap(kMulti, gd), d, 4);
          extreme();
        } else if (multi < 0 && multi > kMultiMinus) {
          e.EncodeSymbol(c.gps_multi, static_cast<uint32_t>(kMulti - multi));
          c.ic_gps.Compress(e, MulWrap(multi, gd), d, 5);
        } else if (multi < 0) {
          e.EncodeSymbol(c.gps_multi, static_cast<uint32_t>(kMulti - kMultiMinus));
          c.ic_gps.Compress(e, MulWrap(kMultiMinus, gd), d, 6);
          extreme();
        } else {
          e.EncodeSymbol(c.gps_multi, 0);
          c.ic_gps.Compress(e, 0, d, 7);
          extreme();
        }
        c.g_time[last] = t;
        return;
      }
      int32_t od = 0;
      if (uint32_t i = other(&od); i && hop < 3) {
        e.EncodeSymbol(c.gps_multi, kMultiCodeFull + i);
        last = (last + i) & 3;
        continue;
      }
      e.EncodeSymbol(c.gps_multi, kMultiCodeFull);
      Full(c, e, t);
      return;
    }
  }

  void Encode(const uint8_t* rec) {
    P14 np;
    np.FromRaw(rec);
    Context* c = ctx[cur].get();
    Encoder& exy = enc[kXY];
    const P14& lp = c->last;
    uint32_t lpr = (lp.ret == 1 ? 1 : 0) + (lp.ret >= lp.nret ? 2 : 0) + (lp.gps_change ? 4 : 0);
    // The decoder switches the context before it reads the other changes: compare with the
    // record of the channel's context.
    const uint32_t ch = np.channel;
    const bool ch_change = ch != cur;
    Context* nc = c;
    if (ch_change) {
      Context& n = Ensure(ch);
      if (n.unused) n.Init(c->last, c->last_rgb, c->last_bytes.data());
      nc = &n;
    }
    P14& p = nc->last;
    const bool psid_change = np.psid != p.psid;
    const bool gps_change = np.gps != p.gps;
    const bool angle_change = np.scan_angle != p.scan_angle;
    const uint32_t last_n = p.nret, last_r = p.ret, n = np.nret, r = np.ret;
    uint32_t cv = (uint32_t{ch_change} << 6) | (uint32_t{psid_change} << 5) |
                  (uint32_t{gps_change} << 4) | (uint32_t{angle_change} << 3) |
                  (uint32_t{n != last_n} << 2);
    if (r != last_r) cv |= r == (last_r + 1) % 16 ? 1 : (r == (last_r + 15) % 16 ? 2 : 3);
    exy.EncodeSymbol(c->changed[lpr], cv);
    if (ch_change) exy.EncodeSymbol(c->scanner_channel, (ch + 3 - cur) % 4);
    cur = ch;
    c = nc;
    if (cv & 4) exy.EncodeSymbol(c->number_of_returns[last_n], n);
    if ((cv & 3) == 3) {
      if (gps_change)
        exy.EncodeSymbol(c->return_number[last_r], r);
      else
        exy.EncodeSymbol(c->return_number_gps_same, (r + 32 - last_r - 2) % 16);
    }
    uint32_t m = kMap6[n][r];
    uint32_t l = Level8(n, r);
    uint32_t cpr = (r == 1 ? 2 : 0) + (r >= n ? 1 : 0);
    uint32_t g = gps_change ? 1 : 0;

    auto dx = static_cast<int32_t>(static_cast<uint32_t>(np.x) - static_cast<uint32_t>(p.x));
    c->ic_dx.Compress(exy, c->mx[(m << 1) | g].Get(), dx, n == 1);
    c->mx[(m << 1) | g].Add(dx);
    uint32_t k = c->ic_dx.k();
    auto dy = static_cast<int32_t>(static_cast<uint32_t>(np.y) - static_cast<uint32_t>(p.y));
    c->ic_dy.Compress(exy, c->my[(m << 1) | g].Get(), dy, (n == 1) + (k < 20 ? ZeroBit0(k) : 20));
    c->my[(m << 1) | g].Add(dy);

    if (changed[kZ]) {
      k = (c->ic_dx.k() + c->ic_dy.k()) / 2;
      c->ic_z.Compress(enc[kZ], c->last_z[l], np.z, (n == 1) + (k < 18 ? ZeroBit0(k) : 18));
      c->last_z[l] = np.z;
    }
    if (changed[kClass]) {
      uint32_t ccc = ((p.classification & 0x1F) << 1) + (cpr == 3 ? 1 : 0);
      enc[kClass].EncodeSymbol(c->classification[ccc], np.classification);
    }
    if (changed[kFlags]) {
      uint32_t lf = (p.edge << 5) | (p.scan_dir << 4) | p.class_flags;
      enc[kFlags].EncodeSymbol(c->flags[lf], (np.edge << 5) | (np.scan_dir << 4) | np.class_flags);
    }
    if (changed[kIntensity]) {
      uint32_t idx = (cpr << 1) | g;
      c->ic_intensity.Compress(enc[kIntensity], c->last_intensity[idx], np.intensity, cpr);
      c->last_intensity[idx] = np.intensity;
    }
    if (changed[kScanAngle] && angle_change)
      c->ic_scan_angle.Compress(enc[kScanAngle], p.scan_angle, np.scan_angle, g);
    if (changed[kUserData])
      enc[kUserData].EncodeSymbol(c->user_data[p.user_data / 4], np.user_data);
    if (changed[kPointSource] && psid_change)
      c->ic_psid.Compress(enc[kPointSource], p.psid, np.psid);
    if (changed[kGps] && gps_change) EncodeGps(*c, np.gps);
    p = np;
    p.gps_change = gps_change;

    if (rgb_layers) {
      const size_t L = 9;
      uint16_t now[4] = {0, 0, 0, 0};
      std::memcpy(now, rec + rgb_off, rgb_layers == 2 ? 8 : 6);
      if (changed[L]) {
        c->rgb.Encode(enc[L], c->last_rgb, now);
        std::memcpy(c->last_rgb, now, 6);
      }
      if (rgb_layers == 2 && changed[L + 1]) {
        Encoder& e = enc[L + 1];
        uint16_t last = c->last_rgb[3], v = now[3];
        uint32_t sym =
            ((last & 0xFF) != (v & 0xFF) ? 1u : 0u) | ((last >> 8) != (v >> 8) ? 2u : 0u);
        e.EncodeSymbol(c->nir_used, sym);
        if (sym & 1) e.EncodeSymbol(c->nir_diff[0], Fold((v & 255) - (last & 255)));
        if (sym & 2) e.EncodeSymbol(c->nir_diff[1], Fold((v >> 8) - (last >> 8)));
        c->last_rgb[3] = v;
      }
    }
    const size_t B = 9 + static_cast<size_t>(rgb_layers);
    for (size_t i = 0; i < nbytes; ++i) {
      if (!changed[B + i]) continue;
      uint8_t v = rec[bytes_off + i];
      enc[B + i].EncodeSymbol(c->bytes[i], Fold(v - c->last_bytes[i]));
      c->last_bytes[i] = v;
    }
  }

  // Which layers vary within the chunk: a layer whose field has the value of the first record
  // in every record stays empty (the decoder then keeps that value).
  void FindChanged(const uint8_t* recs, size_t n) {
    auto varies = [&](size_t off, size_t len, uint8_t mask = 0xFF) {
      for (size_t i = 1; i < n; ++i) {
        const uint8_t* a = recs + off;
        const uint8_t* b = recs + i * record + off;
        for (size_t j = 0; j < len; ++j)
          if ((a[j] ^ b[j]) & mask) return true;
      }
      return false;
    };
    changed.assign(layers, false);
    changed[kXY] = true;
    changed[kZ] = varies(8, 4);
    changed[kClass] = varies(16, 1);
    changed[kFlags] = varies(15, 1, 0xCF);
    changed[kIntensity] = varies(12, 2);
    changed[kScanAngle] = varies(18, 2);
    changed[kUserData] = varies(17, 1);
    changed[kPointSource] = varies(20, 2);
    changed[kGps] = varies(22, 8);
    if (rgb_layers) changed[9] = varies(rgb_off, 6);
    if (rgb_layers == 2) changed[10] = varies(rgb_off + 6, 2);
    for (size_t i = 0; i < nbytes; ++i)
      changed[9 + size_t(rgb_layers) + i] = varies(bytes_off + i, 1);
  }
};

std::string LayeredDecoder::Problem(const std::vector<Item>& items) {
  auto bad = [](const Item& it, const std::string& why) {
    return "item type " + std::to_string(it.type) + " size " + std::to_string(it.size) +
           " version " + std::to_string(it.version) + ": " + why;
  };
  if (items.empty() || items[0].type != kPoint14)
    return "compressor 3 needs POINT14 as the first item";
  for (size_t i = 0; i < items.size(); ++i) {
    const Item& it = items[i];
    if (it.version != 3 && it.version != 4) return bad(it, "layered items of version 3 are known");
    switch (it.type) {
      case kPoint14:
        if (i != 0 || it.size != 30) return bad(it, "POINT14 must come first with 30 bytes");
        break;
      case kRgb14:
      case kRgbNir14:
        if (i != 1 || it.size != (it.type == kRgb14 ? 6 : 8))
          return bad(it, "RGB14/RGBNIR14 must follow POINT14 with 6/8 bytes");
        break;
      case kByte14:
        if (i != items.size() - 1 || it.size == 0) return bad(it, "BYTE14 must come last");
        break;
      case kWavePacket14:
        return bad(it, "WAVEPACKET14 (waveform data) is not supported");
      default:
        return bad(it, "not a layered item (compressor 3 knows POINT14, RGB14, RGBNIR14, BYTE14)");
    }
  }
  return "";
}

LayeredDecoder::LayeredDecoder(const std::vector<Item>& items) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.record = 30;
  for (size_t i = 1; i < items.size(); ++i) {
    if (items[i].type == kRgb14 || items[i].type == kRgbNir14) {
      m.rgb_layers = items[i].type == kRgb14 ? 1 : 2;
      m.rgb_off = m.record;
    } else if (items[i].type == kByte14) {
      m.nbytes = items[i].size;
      m.bytes_off = m.record;
    }
    m.record += items[i].size;
  }
  layer_count_ = 9 + static_cast<size_t>(m.rgb_layers) + m.nbytes;
  m.in.resize(layer_count_);
  m.dec.resize(layer_count_);
  m.changed.assign(layer_count_, false);
  for (size_t i = 0; i < layer_count_; ++i) m.dec[i].SetInput(&m.in[i]);
  m.ctx.resize(4);
}

LayeredDecoder::~LayeredDecoder() = default;

void LayeredDecoder::BeginChunk(const uint8_t* first,
                                const std::vector<std::pair<const uint8_t*, size_t>>& layers,
                                uint64_t layers_offset) {
  Impl& m = *impl_;
  uint64_t off = layers_offset;
  for (size_t i = 0; i < layer_count_; ++i) {
    m.in[i].Reset(layers[i].first, layers[i].second, off);
    off += layers[i].second;
    m.changed[i] = layers[i].second > 0;
    if (m.changed[i]) m.dec[i].Init();
  }
  P14 p;
  p.FromRaw(first);
  uint16_t rgbn[4] = {0, 0, 0, 0};
  if (m.rgb_layers) std::memcpy(rgbn, first + m.rgb_off, m.rgb_layers == 2 ? 8 : 6);
  for (auto& c : m.ctx)
    if (c) c->unused = true;
  m.cur = p.channel;
  m.Ensure(m.cur).Init(p, rgbn, first + m.bytes_off);
}

void LayeredDecoder::Decode(uint8_t* record) { impl_->Decode(record); }

bool LayeredDecoder::overrun() const {
  for (const auto& i : impl_->in)
    if (i.overrun()) return true;
  return false;
}

LayeredEncoder::LayeredEncoder(const std::vector<Item>& items) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.record = 30;
  for (size_t i = 1; i < items.size(); ++i) {
    if (items[i].type == kRgb14 || items[i].type == kRgbNir14) {
      m.rgb_layers = items[i].type == kRgb14 ? 1 : 2;
      m.rgb_off = m.record;
    } else if (items[i].type == kByte14) {
      m.nbytes = items[i].size;
      m.bytes_off = m.record;
    }
    m.record += items[i].size;
  }
  m.layers = 9 + static_cast<size_t>(m.rgb_layers) + m.nbytes;
  m.buf.resize(m.layers);
  m.enc.reserve(m.layers);
  for (size_t i = 0; i < m.layers; ++i) m.enc.emplace_back(&m.buf[i]);
  m.ctx.resize(4);
}

LayeredEncoder::~LayeredEncoder() = default;

void LayeredEncoder::EncodeChunk(const uint8_t* records, size_t n, std::vector<uint8_t>& out) {
  Impl& m = *impl_;
  m.FindChanged(records, n);
  for (size_t i = 0; i < m.layers; ++i) {
    m.buf[i].clear();
    if (m.changed[i]) m.enc[i].Init();
  }
  P14 p;
  p.FromRaw(records);
  uint16_t rgbn[4] = {0, 0, 0, 0};
  if (m.rgb_layers) std::memcpy(rgbn, records + m.rgb_off, m.rgb_layers == 2 ? 8 : 6);
  for (auto& c : m.ctx)
    if (c) c->unused = true;
  m.cur = p.channel;
  m.Ensure(m.cur).Init(p, rgbn, records + m.bytes_off);
  for (size_t i = 1; i < n; ++i) m.Encode(records + i * m.record);
  for (size_t i = 0; i < m.layers; ++i)
    if (m.changed[i]) m.enc[i].Done();
  out.insert(out.end(), records, records + m.record);
  auto put32 = [&](uint32_t v) {
    uint8_t b[4];
    St(b, v);
    out.insert(out.end(), b, b + 4);
  };
  put32(static_cast<uint32_t>(n));
  for (size_t i = 0; i < m.layers; ++i) put32(static_cast<uint32_t>(m.buf[i].size()));
  for (size_t i = 0; i < m.layers; ++i) out.insert(out.end(), m.buf[i].begin(), m.buf[i].end());
}

}  // namespace pw::io::laz
