#version 450
// Trilinear grid sampling with PyTorch grid_sample semantics on a 5-D input (mode bilinear, padding zeros),
// written into an output tensor at a channel offset:
//   out[n, c0 + c, p] = sum over the 8 neighbours (xi, yi, zi) of (ix, iy, iz) inside the volume of
//                       w * vol[n, c, zi, yi, xi]
//   ix = align ? (gx + 1) / 2 * (W - 1) : ((gx + 1) * W - 1) / 2   (iy with gy, H; iz with gz, D)
// grid[n, p] = (gx, gy, gz). One invocation per point: it reads the grid once, computes the 8 weights and offsets,
// then loops over the box's channels.
// Box: samples (gz), channels [ca, ca + cc), points [p0, p0 + pc); every binding starts at the box origin (less
// its skew). The volume binding holds planes [za, za + zn) of each channel (all D planes unless the volume is
// split into slabs along D); this dispatch samples only the points it claims (floor(iz) in [lo, hi), the first
// slab also everything below, the last everything above and NaN), so the slabs together write every point once.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ALIGN = 0;  // align_corners
layout(push_constant) uniform PC {
  uint D, H, W;      // volume extent
  uint P;            // points per sample (the output's channel stride)
  uint pc, cc;       // points and channels in this box
  uint vol_n, vol_c; // volume strides per sample (C * D * H * W) and per channel (D * H * W)
  uint out_n;        // output elements per sample (Ctot * P)
  uint kv, kg, ko;   // skews
  uint za, zn;       // the slab's first plane and plane count
  int lo, hi;        // claimed floor(iz) range
  uint flags;        // 1: first slab, 2: last slab
} pc;
layout(binding = 0) uniform samplerBuffer Vol;   // R32F [N, C, D, H, W] (planes [za, za + zn))
layout(binding = 1) uniform samplerBuffer Grid;  // R32F [N, P, 3]
layout(binding = 2, r32f) uniform writeonly imageBuffer Out;  // R32F [N, Ctot, P]

float unnorm(float g, uint n) {
  const float s = float(n);
  return ALIGN != 0u ? (g + 1.0) / 2.0 * (s - 1.0) : ((g + 1.0) * s - 1.0) / 2.0;
}

void main() {
  const uint p = gl_GlobalInvocationID.x;
  if (p >= pc.pc) return;
  const uint nl = gl_WorkGroupID.z;
  const uint g = pc.kg + (nl * pc.P + p) * 3u;
  const float ix = unnorm(texelFetch(Grid, int(g)).x, pc.W);
  const float iy = unnorm(texelFetch(Grid, int(g + 1u)).x, pc.H);
  const float iz = unnorm(texelFetch(Grid, int(g + 2u)).x, pc.D);
  const float x0 = floor(ix), y0 = floor(iy), z0 = floor(iz);
  const bool first = (pc.flags & 1u) != 0u, last = (pc.flags & 2u) != 0u;
  const bool claimed = last ? (first || !(z0 < float(pc.lo))) : ((first || z0 >= float(pc.lo)) && z0 < float(pc.hi));
  if (!claimed) return;
  const float x1 = x0 + 1.0, y1 = y0 + 1.0, z1 = z0 + 1.0;
  const float Wm = float(pc.W - 1u), Hm = float(pc.H - 1u), Dm = float(pc.D - 1u);
  const bool vx0 = x0 >= 0.0 && x0 <= Wm, vx1 = x1 >= 0.0 && x1 <= Wm;
  const bool vy0 = y0 >= 0.0 && y0 <= Hm, vy1 = y1 >= 0.0 && y1 <= Hm;
  const bool vz0 = z0 >= 0.0 && z0 <= Dm, vz1 = z1 >= 0.0 && z1 <= Dm;
  // Per-axis weights (PyTorch: tnw = (x_bse - ix) * (y_bse - iy) * (z_bse - iz), ...), zero for a tap outside.
  const float ax0 = vx0 ? x1 - ix : 0.0, ax1 = vx1 ? ix - x0 : 0.0;
  const float ay0 = vy0 ? y1 - iy : 0.0, ay1 = vy1 ? iy - y0 : 0.0;
  const float az0 = vz0 ? z1 - iz : 0.0, az1 = vz1 ? iz - z0 : 0.0;
  const float w000 = ax0 * ay0 * az0, w001 = ax1 * ay0 * az0, w010 = ax0 * ay1 * az0, w011 = ax1 * ay1 * az0;
  const float w100 = ax0 * ay0 * az1, w101 = ax1 * ay0 * az1, w110 = ax0 * ay1 * az1, w111 = ax1 * ay1 * az1;
  // Indices of taps inside the volume; 0 for a tap outside (its weight is 0; never converts a NaN or huge float).
  const uint cx0 = vx0 ? uint(x0) : 0u, cx1 = vx1 ? uint(x1) : 0u;
  const uint cy0 = vy0 ? uint(y0) : 0u, cy1 = vy1 ? uint(y1) : 0u;
  const float zaf = float(pc.za);
  const uint cz0 = vz0 ? uint(z0 - zaf) : 0u, cz1 = vz1 ? uint(z1 - zaf) : 0u;  // planes within the slab
  const uint HW = pc.H * pc.W;
  const uint r00 = cz0 * HW + cy0 * pc.W, r01 = cz0 * HW + cy1 * pc.W;
  const uint r10 = cz1 * HW + cy0 * pc.W, r11 = cz1 * HW + cy1 * pc.W;
  const uint o000 = r00 + cx0, o001 = r00 + cx1, o010 = r01 + cx0, o011 = r01 + cx1;
  const uint o100 = r10 + cx0, o101 = r10 + cx1, o110 = r11 + cx0, o111 = r11 + cx1;
  uint f = pc.kv + nl * pc.vol_n;
  uint o = pc.ko + nl * pc.out_n + p;
  for (uint c = 0u; c < pc.cc; c++) {
    const float a = w000 * texelFetch(Vol, int(f + o000)).x + w001 * texelFetch(Vol, int(f + o001)).x +
                    w010 * texelFetch(Vol, int(f + o010)).x + w011 * texelFetch(Vol, int(f + o011)).x;
    const float b = w100 * texelFetch(Vol, int(f + o100)).x + w101 * texelFetch(Vol, int(f + o101)).x +
                    w110 * texelFetch(Vol, int(f + o110)).x + w111 * texelFetch(Vol, int(f + o111)).x;
    imageStore(Out, int(o), vec4(a + b));
    f += pc.vol_c;
    o += pc.P;
  }
}
