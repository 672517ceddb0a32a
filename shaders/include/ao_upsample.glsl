// Depth-aware upsampling of half-resolution AO (ao_blur_half.comp: visibility in r, the texel's
// view z in g, 0 where nothing was drawn) to frame texel `px` at view z `zc`: the four nearest
// half-resolution texels, bilinear weights times depth similarity, so occlusion stays on its own
// side of a silhouette; where no neighbour is at this depth, the one nearest in depth. Shared by
// ao_upsample.comp (the `ao` output) and lighting.frag, so both see the same visibility.
float ao_upsample(sampler2D packed_half, ivec2 px, float zc) {
  ivec2 last = textureSize(packed_half, 0) - 1;
  vec2 f = vec2(px) * 0.5;  // half texel i stands for frame texel 2i
  ivec2 base = ivec2(floor(f));
  vec2 t = f - vec2(base);
  float sum = 0.0, weight = 0.0, nearest = 1.0, best = 1e30;
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 2; ++x) {
      vec2 s = texelFetch(packed_half, min(base + ivec2(x, y), last), 0).rg;
      if (s.g == 0.0) continue;
      float dz = abs(s.g - zc);
      if (dz < best) best = dz, nearest = s.r;
      float w = (x == 1 ? t.x : 1.0 - t.x) * (y == 1 ? t.y : 1.0 - t.y) * max(0.0, 1.0 - dz / (0.05 * abs(zc)));
      sum += w * s.r;
      weight += w;
    }
  return weight > 1e-4 ? sum / weight : nearest;
}
