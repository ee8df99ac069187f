#version 450
// Bilinear grid sampling with PyTorch grid_sample semantics (mode bilinear, padding zeros), written into a voxel
// tensor at a channel offset:
//   out[n, c0 + c, p] = sum over the 4 neighbours (xi, yi) of (ix, iy) inside the map of w * feat[n, c, yi, xi]
//   ix = align ? (gx + 1) / 2 * (Wf - 1) : ((gx + 1) * Wf - 1) / 2   (iy likewise with gy, Hf)
// grid[n, p] = (gx, gy), x along the width. One invocation per point; it loops over the box's channels.
// Box: samples (gz), channels [ca, ca + cc), points [p0, p0 + pc); every binding starts at the box origin
// (less its skew).
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ALIGN = 0;  // align_corners
layout(push_constant) uniform PC {
  uint Hf, Wf;     // feature map extent
  uint P;          // points per sample (the output's channel stride)
  uint pc, cc;     // points and channels in this box
  uint feat_n;     // feature elements per sample (C * Hf * Wf)
  uint out_n;      // output elements per sample (Ctot * P)
  uint kf, kg, ko; // skews
} pc;
layout(binding = 0) uniform samplerBuffer Feat;  // R32F [N, C, Hf, Wf]
layout(binding = 1) uniform samplerBuffer Grid;  // R32F [N, P, 2]
layout(binding = 2, r32f) uniform writeonly imageBuffer Out;  // R32F [N, Ctot, P]

void main() {
  const uint p = gl_GlobalInvocationID.x;
  if (p >= pc.pc) return;
  const uint nl = gl_WorkGroupID.z;
  const uint g = pc.kg + (nl * pc.P + p) * 2u;
  const float gx = texelFetch(Grid, int(g)).x, gy = texelFetch(Grid, int(g + 1u)).x;
  const float W = float(pc.Wf), H = float(pc.Hf);
  const float ix = ALIGN != 0u ? (gx + 1.0) / 2.0 * (W - 1.0) : ((gx + 1.0) * W - 1.0) / 2.0;
  const float iy = ALIGN != 0u ? (gy + 1.0) / 2.0 * (H - 1.0) : ((gy + 1.0) * H - 1.0) / 2.0;
  const float x0 = floor(ix), y0 = floor(iy);
  const float x1 = x0 + 1.0, y1 = y0 + 1.0;
  // PyTorch's weight formulas (nw = (x_se - ix) * (y_se - iy), ...).
  float w00 = (x1 - ix) * (y1 - iy), w01 = (ix - x0) * (y1 - iy);
  float w10 = (x1 - ix) * (iy - y0), w11 = (ix - x0) * (iy - y0);
  const bool vx0 = x0 >= 0.0 && x0 <= W - 1.0, vx1 = x1 >= 0.0 && x1 <= W - 1.0;
  const bool vy0 = y0 >= 0.0 && y0 <= H - 1.0, vy1 = y1 >= 0.0 && y1 <= H - 1.0;
  w00 = (vx0 && vy0) ? w00 : 0.0;
  w01 = (vx1 && vy0) ? w01 : 0.0;
  w10 = (vx0 && vy1) ? w10 : 0.0;
  w11 = (vx1 && vy1) ? w11 : 0.0;
  // Clamped indices (any in-range index works for a zero weight; clamping also avoids overflow far outside).
  const uint cx0 = uint(clamp(x0, 0.0, W - 1.0)), cx1 = uint(clamp(x1, 0.0, W - 1.0));
  const uint cy0 = uint(clamp(y0, 0.0, H - 1.0)), cy1 = uint(clamp(y1, 0.0, H - 1.0));
  const uint o00 = cy0 * pc.Wf + cx0, o01 = cy0 * pc.Wf + cx1, o10 = cy1 * pc.Wf + cx0, o11 = cy1 * pc.Wf + cx1;
  const uint plane = pc.Hf * pc.Wf;
  uint f = pc.kf + nl * pc.feat_n;
  uint o = pc.ko + nl * pc.out_n + p;
  for (uint c = 0u; c < pc.cc; c++) {
    const float v = w00 * texelFetch(Feat, int(f + o00)).x + w01 * texelFetch(Feat, int(f + o01)).x +
                    w10 * texelFetch(Feat, int(f + o10)).x + w11 * texelFetch(Feat, int(f + o11)).x;
    imageStore(Out, int(o), vec4(v));
    f += plane;
    o += pc.P;
  }
}
