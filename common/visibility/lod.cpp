#include "visibility/lod.h"

#include <algorithm>
#include <cmath>

namespace pw::visibility {

double SnapLod(double lod) {
  if (!std::isfinite(lod) || lod <= 0 || lod >= 1) return 1.0;
  double k = std::round(-std::log2(lod));
  return std::max(kMinLod, std::ldexp(1.0, -int(k)));
}

uint64_t LodPoints(uint64_t n, double lod) {
  if (n == 0) return 0;
  if (!(lod < 1)) return n;
  if (!(lod > 0)) return 1;
  double m = std::ceil(lod * double(n));
  return std::clamp<uint64_t>(uint64_t(m), 1, n);
}

double LodSplatScale(double lod) {
  if (!(lod > 0) || lod >= 1) return 1.0;
  return 1.0 / std::sqrt(lod);
}

double AdaptiveLod(double user_lod, double speed, const AdaptiveLodOptions& opt) {
  double lod = SnapLod(user_lod);
  if (!(speed > 0) || !(opt.reference_speed > 0) || !std::isfinite(speed)) return lod;
  int halvings = int(std::floor(std::log2(1.0 + speed / opt.reference_speed)));
  halvings = std::clamp(halvings, 0, 30);
  return std::max(std::min(opt.min_lod, lod), std::ldexp(lod, -halvings));
}

}  // namespace pw::visibility
