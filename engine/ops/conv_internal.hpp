// Shared by the conv family's host code (conv.cpp: direct implicit GEMM; conv_winograd.cpp: Winograd along x,
// whose per-xi GEMMs run the same conv_igemm kernel). Internal to engine/ops.
#pragma once
#include <cstdint>

namespace snvc::ops::detail {

// Positions per tile (TM in conv_igemm.glsl) for a dispatch of `positions` iteration positions (tiles span rows):
// 12 is ~10% faster per position than 8 on lavapipe (`snvc bench ops`), 8 wastes less on tiny dispatches.
inline uint32_t tile_rows(uint64_t positions) {
  const uint64_t pad8 = (positions + 7) / 8 * 8, pad12 = (positions + 11) / 12 * 12;
  return pad12 * 9 < pad8 * 10 ? 12 : 8;
}

// conv_igemm.glsl's push constants.
struct ConvPush {
  uint32_t Wj, Hj, Dj, npos, tiles, tile0, Co, Co4p, K4p, Wp, HpWp, n_in, sx, sy, sz;
  uint32_t Wo, Ho, Do, osx, osy, osz, ax, ay, az;
  uint32_t in0 = 0, out0 = 0, res0 = 0;
  uint32_t nxi = 1, wxi = 0;
};

inline uint32_t round_up(uint32_t v, uint32_t m) { return (v + m - 1) / m * m; }

}  // namespace snvc::ops::detail
