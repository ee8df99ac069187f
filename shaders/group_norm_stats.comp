#version 450
// GroupNorm pass 1 of 3: partial statistics. A group (n, g) is the contiguous range of M = (C/G) * spatial elements
// of channels [g*C/G, (g+1)*C/G) of sample n. It is cut into parts of `chunk` elements; one workgroup per part,
// each of its 64 invocations summing every 64th element of the part, shifted by the part's first element K
// (which keeps E[d^2] - E[d]^2 free of cancellation). Each invocation writes its own (count, mean, M2) slot:
//   Part[((group*P + part)*64 + lane)*3 + {0, 1, 2}]
// No shared memory and no subgroup operations: pass 2 combines the slots.
// Box: groups (gz) x parts [p0, p0 + gx); bindings start at the box origin (less their skew).
layout(local_size_x = 64) in;
layout(push_constant) uniform PC {
  uint M;       // elements per group
  uint chunk;   // elements per part
  uint P;       // parts per group
  uint p0;      // first part of this box
  uint kx, kp;  // skews
} pc;
layout(binding = 0) uniform samplerBuffer X;
layout(binding = 1, r32f) uniform writeonly imageBuffer Part;

void main() {
  const uint part = gl_WorkGroupID.x, gl = gl_WorkGroupID.z, lane = gl_LocalInvocationID.x;
  const uint start = (pc.p0 + part) * pc.chunk;
  const uint cnt = min(pc.chunk, pc.M - start);
  const uint base = pc.kx + gl * pc.M + part * pc.chunk;
  const float K = texelFetch(X, int(base)).x;
  float s1 = 0.0, s2 = 0.0;
  uint n = 0u;
  for (uint e = lane; e < cnt; e += 64u) {
    const float d = texelFetch(X, int(base + e)).x - K;
    s1 += d;
    s2 += d * d;
    n++;
  }
  const float fn = float(n);
  const float mean = n > 0u ? K + s1 / fn : 0.0;
  const float m2 = n > 0u ? max(s2 - s1 * s1 / fn, 0.0) : 0.0;
  const uint slot = pc.kp + ((gl * pc.P + part) * 64u + lane) * 3u;
  imageStore(Part, int(slot), vec4(fn));
  imageStore(Part, int(slot + 1u), vec4(mean));
  imageStore(Part, int(slot + 2u), vec4(m2));
}
