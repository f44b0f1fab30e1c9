#include "io/laz_codec.h"

namespace pw::io::laz {

IntegerCoder::IntegerCoder(bool decoder, uint32_t bits, uint32_t contexts, uint32_t bits_high,
                           uint32_t range)
    : bits_high_(bits_high) {
  if (range) {
    corr_bits_ = 0;
    range_ = range;
    while (range) {
      range >>= 1;
      ++corr_bits_;
    }
    if (range_ == (1u << (corr_bits_ - 1))) --corr_bits_;
    min_ = -static_cast<int32_t>(range_ / 2);
    max_ = static_cast<int32_t>(static_cast<int64_t>(min_) + range_ - 1);
  } else if (bits && bits < 32) {
    corr_bits_ = bits;
    range_ = 1u << bits;
    min_ = -static_cast<int32_t>(range_ / 2);
    max_ = static_cast<int32_t>(static_cast<int64_t>(min_) + range_ - 1);
  } else {
    corr_bits_ = 32;
    range_ = 0;
    min_ = INT32_MIN;
    max_ = INT32_MAX;
  }
  bits_.reserve(contexts);
  for (uint32_t i = 0; i < contexts; ++i) bits_.emplace_back(corr_bits_ + 1, decoder);
  corr_.reserve(corr_bits_);
  for (uint32_t i = 1; i <= corr_bits_; ++i)
    corr_.emplace_back(i <= bits_high_ ? (1u << i) : (1u << bits_high_), decoder);
}

void IntegerCoder::Init() {
  for (auto& m : bits_) m.Init();
  bit0_.Init();
  for (auto& m : corr_) m.Init();
  k_ = 0;
}

void IntegerCoder::WriteCorrector(Encoder& e, int32_t c, SymbolModel& mbits) {
  // k such that c lies in [-(2^k - 1), -(2^(k-1))] or [2^(k-1) + 1, 2^k]; k = 0 for 0 and 1.
  uint32_t c1 =
      c <= 0 ? static_cast<uint32_t>(-static_cast<int64_t>(c)) : static_cast<uint32_t>(c) - 1;
  uint32_t k = 0;
  while (c1) {
    c1 >>= 1;
    ++k;
  }
  k_ = k;
  e.EncodeSymbol(mbits, k);
  if (k == 0) {
    e.EncodeBit(bit0_, static_cast<uint32_t>(c));
    return;
  }
  if (k >= 32) return;  // c == INT32_MIN
  int64_t v = c;
  if (v < 0)
    v += (int64_t{1} << k) - 1;
  else
    v -= 1;
  if (k <= bits_high_) {
    e.EncodeSymbol(corr_[k - 1], static_cast<uint32_t>(v));
  } else {
    uint32_t k1 = k - bits_high_;
    uint32_t low = static_cast<uint32_t>(v) & ((1u << k1) - 1);
    e.EncodeSymbol(corr_[k - 1], static_cast<uint32_t>(v >> k1));
    e.WriteBits(k1, low);
  }
}

void Median5::Add(int32_t v) {
  if (high_) {
    if (v < v_[2]) {
      v_[4] = v_[3];
      v_[3] = v_[2];
      if (v < v_[0]) {
        v_[2] = v_[1];
        v_[1] = v_[0];
        v_[0] = v;
      } else if (v < v_[1]) {
        v_[2] = v_[1];
        v_[1] = v;
      } else {
        v_[2] = v;
      }
    } else {
      if (v < v_[3]) {
        v_[4] = v_[3];
        v_[3] = v;
      } else {
        v_[4] = v;
      }
      high_ = false;
    }
  } else {
    if (v_[2] < v) {
      v_[0] = v_[1];
      v_[1] = v_[2];
      if (v_[4] < v) {
        v_[2] = v_[3];
        v_[3] = v_[4];
        v_[4] = v;
      } else if (v_[3] < v) {
        v_[2] = v_[3];
        v_[3] = v;
      } else {
        v_[2] = v;
      }
    } else {
      if (v_[1] < v) {
        v_[0] = v_[1];
        v_[1] = v;
      } else {
        v_[0] = v;
      }
      high_ = true;
    }
  }
}

}  // namespace pw::io::laz
