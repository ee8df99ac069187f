#version 450
// Photometric cost of moved point sets (include/snvc/ops/stereo_cost.hpp): workgroup (k, b) = (offset k, box b);
// its 64 invocations stride over the box's points and reduce the sum of |left - right| and the count inside both
// images.
layout(local_size_x = 64) in;
layout(push_constant) uniform PC {
  vec4 p2[3];           // rows of P2
  vec4 p3[3];           // rows of P3
  float lam0, step;     // offset k is lam0 + k * step metres
  uint W, H;            // image size
  float min_inside;     // share of the points that must be inside both images
  uint second_fixed;    // 1: the right image's points do not move with the offset
} pc;
layout(binding = 0) uniform samplerBuffer Left;    // [H, W]
layout(binding = 1) uniform samplerBuffer Right;   // [H, W]
layout(binding = 2) uniform samplerBuffer Points;  // RGBA32F: (x, y, z, unused)
layout(binding = 3) uniform samplerBuffer Boxes;   // RGBA32F, three texels per box: (first, count, 0, 0), (u, 0), (d, 0)
layout(binding = 4, r32f) uniform writeonly imageBuffer Cost;  // [B, offsets]

shared float s_sum[64];
shared uint s_in[64];
shared uint s_near[64];

// Bilinear grey level at (u, v); false outside [0, W - 1) x [0, H - 1).
bool bilinear(samplerBuffer img, vec2 p, out float g) {
  if (!(p.x >= 0.0 && p.y >= 0.0 && p.x < float(pc.W - 1u) && p.y < float(pc.H - 1u))) return false;
  const vec2 f0 = floor(p);
  const vec2 f = p - f0;
  const int i = int(f0.y) * int(pc.W) + int(f0.x);
  const float a = texelFetch(img, i).x, b = texelFetch(img, i + 1).x;
  const float c = texelFetch(img, i + int(pc.W)).x, d = texelFetch(img, i + int(pc.W) + 1).x;
  g = mix(mix(a, b, f.x), mix(c, d, f.x), f.y);
  return true;
}

void main() {
  const uint k = gl_WorkGroupID.x, b = gl_WorkGroupID.y, t = gl_LocalInvocationID.x;
  const vec4 head = texelFetch(Boxes, int(3u * b));
  const vec3 u = texelFetch(Boxes, int(3u * b + 1u)).xyz;
  const vec3 d = texelFetch(Boxes, int(3u * b + 2u)).xyz;
  const uint first = uint(head.x), count = uint(head.y);
  const vec3 shift = (pc.lam0 + float(k) * pc.step) * u;
  float sum = 0.0;
  uint inside = 0u, near = 0u;
  for (uint i = t; i < count; i += 64u) {
    const vec3 p = texelFetch(Points, int(first + i)).xyz;
    const vec4 q = vec4(p + shift, 1.0);
    const vec4 q2 = vec4((pc.second_fixed != 0u ? p : q.xyz) + d, 1.0);
    if (q.z < 0.5 || q2.z < 0.5) near = 1u;
    const vec3 l = vec3(dot(pc.p2[0], q), dot(pc.p2[1], q), dot(pc.p2[2], q));
    const vec3 r = vec3(dot(pc.p3[0], q2), dot(pc.p3[1], q2), dot(pc.p3[2], q2));
    float a, c;
    if (bilinear(Left, l.xy / l.z, a) && bilinear(Right, r.xy / r.z, c)) {
      sum += abs(a - c);
      inside++;
    }
  }
  s_sum[t] = sum;
  s_in[t] = inside;
  s_near[t] = near;
  barrier();
  for (uint s = 32u; s > 0u; s >>= 1u) {
    if (t < s) {
      s_sum[t] += s_sum[t + s];
      s_in[t] += s_in[t + s];
      s_near[t] |= s_near[t + s];
    }
    barrier();
  }
  if (t == 0u) {
    const bool ok = s_near[0] == 0u && count > 0u && float(s_in[0]) >= pc.min_inside * float(count);
    imageStore(Cost, int(b * gl_NumWorkGroups.x + k), vec4(ok ? s_sum[0] / float(s_in[0]) : -1.0));
  }
}
