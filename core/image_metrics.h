#pragma once
#include <cstdint>
#include <vector>

#include "core/ladder.h"

namespace showroom {

// RMSE, PSNR (peak 1), max |a - b| over the masked pixels of single-channel w x h images, and the
// mean SSIM (Wang et al. 2004, 7x7 box windows, L = 1) of the windows centred on them;
// `abs_error` gets |a - b| per pixel (0 outside the mask).
LadderError compare_images(const std::vector<float>& a, const std::vector<float>& b, const std::vector<bool>& mask, uint32_t w,
                           uint32_t h, std::vector<float>* abs_error);

}  // namespace showroom
