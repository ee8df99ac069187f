#version 450
#extension GL_EXT_control_flow_attributes : enable
// Linear resize, PyTorch F.interpolate semantics (bilinear for D3 == 0, trilinear for D3 == 1):
//   in [Q, Di, Hi, Wi] -> out [Q, Do, Ho, Wo] (2D: Di = Do = 1), q = n*C + c, output plane a = q*Do + z.
// Per axis (scale s from the host in fp32): src = d*s (ALIGN) or max((d + 0.5)*s - 0.5, 0); i0 = floor(src)
// (at most n_in - 1), i1 = min(i0 + 1, n_in - 1), weight of i1 = src - i0.
// One box of output (a, y, x) = (a0 + gz, y0 + gy, x0 + x); indices are absolute, less the element index of the
// binding's first texel (ib / ob; uint arithmetic wraps back into range). 4 columns per invocation, 64 apart.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ALIGN = 1;
layout(constant_id = 1) const uint D3 = 0;
layout(push_constant) uniform PC {
  uint ex, x0, y0, a0;
  uint Do, Di, Hi, Wi, Ho, Wo;
  uint ib, ob;
  float sz, sy, sx;
} pc;
layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1, r32f) uniform writeonly imageBuffer Out;

void taps(uint d, uint n, float s, out uint i0, out uint i1, out float l1) {
  float src = ALIGN != 0u ? float(d) * s : max((float(d) + 0.5) * s - 0.5, 0.0);
  i0 = min(uint(src), n - 1u);
  i1 = min(i0 + 1u, n - 1u);
  l1 = clamp(src - float(i0), 0.0, 1.0);
}

float at(uint i) { return texelFetch(In, int(i)).x; }

void main() {
  const uint a = pc.a0 + gl_WorkGroupID.z, y = pc.y0 + gl_WorkGroupID.y;
  uint p0 = a, p1 = a;
  float lz1 = 0.0;
  if (D3 != 0u) {
    const uint q = a / pc.Do, z = a - q * pc.Do;
    uint z0, z1;
    taps(z, pc.Di, pc.sz, z0, z1, lz1);
    p0 = q * pc.Di + z0;
    p1 = q * pc.Di + z1;
  }
  uint y0, y1;
  float ly1;
  taps(y, pc.Hi, pc.sy, y0, y1, ly1);
  const float ly0 = 1.0 - ly1, lz0 = 1.0 - lz1;
  const uint r00 = (p0 * pc.Hi + y0) * pc.Wi - pc.ib, r01 = (p0 * pc.Hi + y1) * pc.Wi - pc.ib;
  const uint r10 = (p1 * pc.Hi + y0) * pc.Wi - pc.ib, r11 = (p1 * pc.Hi + y1) * pc.Wi - pc.ib;
  const uint orow = (a * pc.Ho + y) * pc.Wo - pc.ob;
  [[unroll]] for (uint j = 0u; j < 4u; j++) {
    const uint xo = gl_WorkGroupID.x * 256u + j * 64u + gl_LocalInvocationID.x;
    if (xo < pc.ex) {
      const uint x = pc.x0 + xo;
      uint x0, x1;
      float lx1;
      taps(x, pc.Wi, pc.sx, x0, x1, lx1);
      const float lx0 = 1.0 - lx1;
      float v = ly0 * (lx0 * at(r00 + x0) + lx1 * at(r00 + x1)) + ly1 * (lx0 * at(r01 + x0) + lx1 * at(r01 + x1));
      if (D3 != 0u) {
        const float w = ly0 * (lx0 * at(r10 + x0) + lx1 * at(r10 + x1)) + ly1 * (lx0 * at(r11 + x0) + lx1 * at(r11 + x1));
        v = lz0 * v + lz1 * w;
      }
      imageStore(Out, int(orow + x), vec4(v));
    }
  }
}
