#version 450
// GroupNorm pass 2 of 3: one invocation per group combines its P*64 (count, mean, M2) slots (Chan et al.'s
// pairwise update), then writes per channel
//   Table[(n*C + c)*3 + {0, 1, 2}] = (a = gamma[c] / sqrt(var + eps), mean, beta[c])
// so that pass 3 is y = act((x - mean) * a + beta) (subtracting first keeps inputs with a large mean exact). Box: groups [g0, g0 + e2); Part and Table start at the box origin.
layout(local_size_x = 64) in;
layout(push_constant) uniform PC {
  uint e2;          // groups in this box
  uint g0;          // first group (n*G + g) of this box
  uint G, Cg, C, P; // groups per sample, channels per group, channels, parts per group
  float eps;
  uint kp, ka, kt;  // skews
} pc;
layout(binding = 0) uniform samplerBuffer Part;
layout(binding = 1) uniform samplerBuffer Affine;  // gamma[0, C) then beta[C, 2C)
layout(binding = 2, r32f) uniform writeonly imageBuffer Table;

void main() {
  const uint gi = gl_GlobalInvocationID.x;
  if (gi >= pc.e2) return;
  float n = 0.0, mean = 0.0, m2 = 0.0;
  const uint slots = pc.P * 64u;
  uint s = pc.kp + gi * slots * 3u;
  for (uint i = 0u; i < slots; i++, s += 3u) {
    const float nb = texelFetch(Part, int(s)).x;
    if (nb == 0.0) continue;
    const float mb = texelFetch(Part, int(s + 1u)).x, m2b = texelFetch(Part, int(s + 2u)).x;
    const float nab = n + nb;
    const float delta = mb - mean;
    mean += delta * (nb / nab);
    m2 += m2b + delta * delta * (n * nb / nab);
    n = nab;
  }
  const float rstd = 1.0 / sqrt(m2 / n + pc.eps);
  const uint g = (pc.g0 + gi) % pc.G;
  for (uint j = 0u; j < pc.Cg; j++) {
    const uint c = g * pc.Cg + j;
    const float a = texelFetch(Affine, int(pc.ka + c)).x * rstd;
    const float b = texelFetch(Affine, int(pc.ka + pc.C + c)).x;
    const uint t = pc.kt + (gi * pc.Cg + j) * 3u;
    imageStore(Table, int(t), vec4(a));
    imageStore(Table, int(t + 1u), vec4(mean));
    imageStore(Table, int(t + 2u), vec4(b));
  }
}
