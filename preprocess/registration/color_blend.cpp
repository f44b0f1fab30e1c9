#include "color_blend.h"

#include <algorithm>
#include <cmath>

namespace pw::reg {

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Chebyshev(const double* a, const double* b) {
  return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

double Cosine(const ColorSample& c, const BlendOptions& o) {
  return o.negative_cos == BlendOptions::NegativeCos::kClamp ? std::max(c.cos_theta, 0.0)
                                                             : std::abs(c.cos_theta);
}

}  // namespace

std::optional<BlendOptions::Method> ParseBlendMethod(std::string_view name) {
  using M = BlendOptions::Method;
  if (name == "blend") return M::kBlend;
  if (name == "closest") return M::kClosest;
  if (name == "angle") return M::kSmallestAngle;
  if (name == "mean") return M::kMean;
  return std::nullopt;
}

BlendResult BlendColors(const std::vector<ColorSample>& samples, const BlendOptions& o) {
  BlendResult r;
  std::vector<const ColorSample*> s;
  s.reserve(samples.size());
  for (const auto& c : samples)
    if (std::isfinite(c.rgb[0]) && std::isfinite(c.rgb[1]) && std::isfinite(c.rgb[2]) &&
        std::isfinite(c.cos_theta) && std::isfinite(c.distance) && c.distance > 0)
      s.push_back(&c);
  if (s.empty()) return r;
  r.valid = true;
  std::vector<double> ch(s.size());
  for (int k = 0; k < 3; ++k) {
    for (size_t i = 0; i < s.size(); ++i) ch[i] = s[i]->rgb[k];
    r.median[k] = Median(ch);
  }
  using M = BlendOptions::Method;
  if (o.method == M::kMean) {
    for (const ColorSample* c : s)
      for (int k = 0; k < 3; ++k) r.rgb[k] += c->rgb[k] / double(s.size());
    r.used = s.size();
    return r;
  }
  if (o.method == M::kClosest || o.method == M::kSmallestAngle) {
    const ColorSample* best = s[0];
    for (const ColorSample* c : s)
      if (o.method == M::kClosest ? c->distance < best->distance : Cosine(*c, o) > Cosine(*best, o))
        best = c;
    for (int k = 0; k < 3; ++k) r.rgb[k] = best->rgb[k];
    r.used = 1;
    return r;
  }
  double wsum = 0, acc[3] = {0, 0, 0};
  for (const ColorSample* c : s) {
    if (Chebyshev(c->rgb, r.median) > o.reject_threshold) {
      ++r.rejected;
      continue;
    }
    const double w = Cosine(*c, o) / c->distance;
    if (!(w > 0)) continue;
    ++r.used;
    wsum += w;
    for (int k = 0; k < 3; ++k) acc[k] += w * c->rgb[k];
  }
  if (wsum > 0) {
    for (int k = 0; k < 3; ++k) r.rgb[k] = acc[k] / wsum;
    return r;
  }
  // Every sample rejected or weightless: the sample nearest the median (first on ties).
  r.fallback = true;
  r.used = 0;
  const ColorSample* best = s[0];
  double bd = Chebyshev(best->rgb, r.median);
  for (const ColorSample* c : s) {
    const double d = Chebyshev(c->rgb, r.median);
    if (d < bd) {
      bd = d;
      best = c;
    }
  }
  for (int k = 0; k < 3; ++k) r.rgb[k] = best->rgb[k];
  return r;
}

}  // namespace pw::reg
