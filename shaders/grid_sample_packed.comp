#version 450
// Stereo grid sampling straight into a convolution's packed input (ops/conv.hpp PackedLayout), so that the
// voxel tensor [N, 2C, D, H, W] (left features in channels [0, C), right in [C, 2C)) is never written in NCDHW:
//   Out[((n*C4 + c4)*Dp + zp)*Hp*Wp + yp*Wp + xp][j] = voxel[n, 4*c4 + j, zp - pad_d, yp - pad_h, xp - pad_w]
// and 0 in the padding. The voxel value is PyTorch's grid_sample (bilinear, zeros padding) of the view's feature
// map at the view's grid point p = (z*H + y)*W + x; C is a multiple of 4, so a block never mixes the views.
// One invocation per packed texel; every binding starts at the first sample of this dispatch.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ALIGN = 0;  // align_corners
layout(push_constant) uniform PC {
  uint C, C4;            // channels per view; channel blocks of both views (2C/4)
  uint Hf, Wf;           // feature map extent
  uint D, H, W;          // voxel extent (P = D*H*W points)
  uint Dp, Hp, Wp;       // packed extent
  uint pad_d, pad_h, pad_w;
} pc;
layout(binding = 0) uniform samplerBuffer FeatL;  // R32F [n, C, Hf, Wf]
layout(binding = 1) uniform samplerBuffer FeatR;
layout(binding = 2) uniform samplerBuffer GridL;  // R32F [n, P, 2]
layout(binding = 3) uniform samplerBuffer GridR;
layout(binding = 4, rgba32f) uniform writeonly imageBuffer Out;

void main() {
  const uint xy = gl_GlobalInvocationID.x;
  if (xy >= pc.Hp * pc.Wp) return;
  const uint zp = gl_GlobalInvocationID.y;
  const uint slab = gl_GlobalInvocationID.z;
  const uint n = slab / pc.C4, c4 = slab % pc.C4;
  const uint yp = xy / pc.Wp, xp = xy % pc.Wp;
  vec4 v = vec4(0.0);
  const int z = int(zp) - int(pc.pad_d), y = int(yp) - int(pc.pad_h), x = int(xp) - int(pc.pad_w);
  if (z >= 0 && z < int(pc.D) && y >= 0 && y < int(pc.H) && x >= 0 && x < int(pc.W)) {
    const uint P = pc.D * pc.H * pc.W;
    const uint p = (uint(z) * pc.H + uint(y)) * pc.W + uint(x);
    const bool right = c4 * 4u >= pc.C;
    const uint g = (n * P + p) * 2u;
    const float gx = right ? texelFetch(GridR, int(g)).x : texelFetch(GridL, int(g)).x;
    const float gy = right ? texelFetch(GridR, int(g + 1u)).x : texelFetch(GridL, int(g + 1u)).x;
    const float Wf = float(pc.Wf), Hf = float(pc.Hf);
    const float ix = ALIGN != 0u ? (gx + 1.0) / 2.0 * (Wf - 1.0) : ((gx + 1.0) * Wf - 1.0) / 2.0;
    const float iy = ALIGN != 0u ? (gy + 1.0) / 2.0 * (Hf - 1.0) : ((gy + 1.0) * Hf - 1.0) / 2.0;
    const float x0 = floor(ix), y0 = floor(iy), x1 = x0 + 1.0, y1 = y0 + 1.0;
    // PyTorch's weight formulas, zero for neighbours outside the map (the same as shaders/grid_sample.comp).
    float w00 = (x1 - ix) * (y1 - iy), w01 = (ix - x0) * (y1 - iy);
    float w10 = (x1 - ix) * (iy - y0), w11 = (ix - x0) * (iy - y0);
    const bool vx0 = x0 >= 0.0 && x0 <= Wf - 1.0, vx1 = x1 >= 0.0 && x1 <= Wf - 1.0;
    const bool vy0 = y0 >= 0.0 && y0 <= Hf - 1.0, vy1 = y1 >= 0.0 && y1 <= Hf - 1.0;
    w00 = (vx0 && vy0) ? w00 : 0.0;
    w01 = (vx1 && vy0) ? w01 : 0.0;
    w10 = (vx0 && vy1) ? w10 : 0.0;
    w11 = (vx1 && vy1) ? w11 : 0.0;
    const uint cx0 = uint(clamp(x0, 0.0, Wf - 1.0)), cx1 = uint(clamp(x1, 0.0, Wf - 1.0));
    const uint cy0 = uint(clamp(y0, 0.0, Hf - 1.0)), cy1 = uint(clamp(y1, 0.0, Hf - 1.0));
    const uint o00 = cy0 * pc.Wf + cx0, o01 = cy0 * pc.Wf + cx1, o10 = cy1 * pc.Wf + cx0, o11 = cy1 * pc.Wf + cx1;
    const uint plane = pc.Hf * pc.Wf;
    const uint c0 = (right ? c4 * 4u - pc.C : c4 * 4u);
    uint f = (n * pc.C + c0) * plane;
    for (uint j = 0u; j < 4u; j++) {
      const float a = right ? texelFetch(FeatR, int(f + o00)).x : texelFetch(FeatL, int(f + o00)).x;
      const float b = right ? texelFetch(FeatR, int(f + o01)).x : texelFetch(FeatL, int(f + o01)).x;
      const float c = right ? texelFetch(FeatR, int(f + o10)).x : texelFetch(FeatL, int(f + o10)).x;
      const float d = right ? texelFetch(FeatR, int(f + o11)).x : texelFetch(FeatL, int(f + o11)).x;
      v[j] = w00 * a + w01 * b + w10 * c + w11 * d;
      f += plane;
    }
  }
  imageStore(Out, int(slab * pc.Dp * pc.Hp * pc.Wp + zp * pc.Hp * pc.Wp + xy), v);
}
