#version 450
// Plane-sweep concatenation volume, one half per dispatch (RIGHT = 0: the left half, RIGHT = 1: the right half):
//   left:  out[n, c, k, p]     = left[n, c, p]                       (p = h * W + w)
//   right: out[n, C + c, k, p] = (1 - t) * right[n, c, h, x0] + t * right[n, c, h, x1] at x = w - shift[n, k],
//          x0 = floor(x), x1 = min(x0 + 1, W - 1), t = x - x0; 0 when x < 0 or x > W - 1.
// x is split exactly as (w - floor(s)) - fract(s), so x0 and both weights carry no rounding of w - s.
// One invocation per output column p of one (sample, channel) row; it loops over the box's planes.
// Box: samples (gz), channels (gy), planes [0, kc); every binding starts at the box origin (less its skew).
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint RIGHT = 0;
layout(push_constant) uniform PC {
  uint W, HW;        // feature row width, plane size
  uint kc;           // planes in this box
  uint in_n;         // input elements per sample (C * HW)
  uint out_c, out_n; // output strides: per channel (D * HW), per sample (2C * D * HW)
  uint D;            // shift elements per sample
  uint ki, ks, ko;   // skews
} pc;
layout(binding = 0) uniform samplerBuffer In;     // R32F [N, C, H, W] (left or right)
layout(binding = 1) uniform samplerBuffer Shift;  // R32F [N, D]
layout(binding = 2, r32f) uniform writeonly imageBuffer Out;  // R32F [N, 2C, D, H, W]

void main() {
  const uint p = gl_GlobalInvocationID.x;
  if (p >= pc.HW) return;
  const uint cl = gl_WorkGroupID.y, nl = gl_WorkGroupID.z;
  const uint ib = pc.ki + nl * pc.in_n + cl * pc.HW;
  uint o = pc.ko + nl * pc.out_n + cl * pc.out_c + p;
  if (RIGHT == 0u) {
    const vec4 v = vec4(texelFetch(In, int(ib + p)).x);
    for (uint k = 0u; k < pc.kc; k++) {
      imageStore(Out, int(o), v);
      o += pc.HW;
    }
  } else {
    const uint w = p % pc.W;
    const uint row = ib + p - w;
    const float Wm1 = float(pc.W - 1u);
    const uint sb = pc.ks + nl * pc.D;
    for (uint k = 0u; k < pc.kc; k++) {
      const float s = texelFetch(Shift, int(sb + k)).x;
      const float si = floor(s), sf = s - si;  // both exact
      const float m = float(w) - si;           // an integer; x = m - sf
      const bool whole = sf == 0.0;
      // x >= 0 and x <= W - 1 (false for a NaN or infinite shift).
      const bool valid = (m >= 1.0 || (m == 0.0 && whole)) && m <= Wm1;
      const float x0 = whole ? m : m - 1.0;
      const float w0 = whole ? 1.0 : sf, w1 = whole ? 0.0 : 1.0 - sf;
      // In range when valid; index 0 otherwise (never converts a NaN or huge float).
      const uint i0 = valid ? uint(x0) : 0u, i1 = valid ? uint(min(x0 + 1.0, Wm1)) : 0u;
      const float v = w0 * texelFetch(In, int(row + i0)).x + w1 * texelFetch(In, int(row + i1)).x;
      imageStore(Out, int(o), vec4(valid ? v : 0.0));
      o += pc.HW;
    }
  }
}
