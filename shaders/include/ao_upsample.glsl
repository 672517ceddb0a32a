// Depth-aware upsampling of a half-resolution image whose channel `z_channel` holds each texel's
// view z (0 where nothing was drawn) to frame texel `px` at view z `zc`: the four nearest
// half-resolution texels, bilinear weights times depth similarity, so light stays on its own side
// of a silhouette; where no neighbour is at this depth, the one nearest in depth (`fallback` where
// none was drawn). Shared by ao_upsample.comp (the `ao` output) and lighting.frag, so both see the
// same visibility; the lighting's added light (the bounce's probe grid) too.
vec4 depth_aware_upsample(sampler2D half_image, ivec2 px, float zc, int z_channel, vec4 fallback) {
  ivec2 last = textureSize(half_image, 0) - 1;
  vec2 f = vec2(px) * 0.5;  // half texel i stands for frame texel 2i
  ivec2 base = ivec2(floor(f));
  vec2 t = f - vec2(base);
  vec4 sum = vec4(0.0), nearest = fallback;
  float weight = 0.0, best = 1e30;
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 2; ++x) {
      vec4 s = texelFetch(half_image, min(base + ivec2(x, y), last), 0);
      float z = s[z_channel];
      if (z == 0.0) continue;
      float dz = abs(z - zc);
      if (dz < best) best = dz, nearest = s;
      float w = (x == 1 ? t.x : 1.0 - t.x) * (y == 1 ? t.y : 1.0 - t.y) * max(0.0, 1.0 - dz / (0.05 * abs(zc)));
      sum += w * s;
      weight += w;
    }
  return weight > 1e-4 ? sum / weight : nearest;
}

// Half-resolution AO (ao_blur_half.comp: visibility in r, view z in g).
float ao_upsample(sampler2D packed_half, ivec2 px, float zc) { return depth_aware_upsample(packed_half, px, zc, 1, vec4(1.0)).r; }
