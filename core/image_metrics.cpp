// Image differences: the ladder's error against its reference and showroom-batch's against goldens.
#include "core/image_metrics.h"

#include <algorithm>
#include <cmath>

namespace showroom {

LadderError compare_images(const std::vector<float>& a, const std::vector<float>& b, const std::vector<bool>& mask, uint32_t w,
                           uint32_t h, std::vector<float>* abs_error) {
  LadderError e;
  double se = 0;
  size_t n = 0;
  abs_error->assign(a.size(), 0.0f);
  for (size_t i = 0; i < a.size(); ++i)
    if (mask[i]) {
      double d = double(a[i]) - b[i];
      se += d * d;
      e.max_abs = std::max(e.max_abs, std::abs(d));
      (*abs_error)[i] = float(std::abs(d));
      ++n;
    }
  if (!n) return e;
  e.rmse = std::sqrt(se / n);
  e.psnr_db = e.rmse > 1e-5 ? 20.0 * std::log10(1.0 / e.rmse) : 100.0;
  const double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  double ssim = 0;
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      if (!mask[size_t(y) * w + x]) continue;
      double ma = 0, mb = 0, va = 0, vb = 0, cov = 0;
      int count = 0;
      for (int dy = -3; dy <= 3; ++dy)
        for (int dx = -3; dx <= 3; ++dx) {
          int xx = std::clamp(int(x) + dx, 0, int(w) - 1), yy = std::clamp(int(y) + dy, 0, int(h) - 1);
          double pa = a[size_t(yy) * w + xx], pb = b[size_t(yy) * w + xx];
          ma += pa, mb += pb, va += pa * pa, vb += pb * pb, cov += pa * pb;
          ++count;
        }
      ma /= count, mb /= count;
      va = va / count - ma * ma, vb = vb / count - mb * mb, cov = cov / count - ma * mb;
      ssim += ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
    }
  e.ssim = ssim / n;
  return e;
}
}  // namespace showroom
