#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution, rows of 8 lanes exchanging through shared memory (any device subgroup size),
// 12 output positions per tile (body: conv_igemm.glsl).
#define XSHARED
#define SG_INT 8
#define SG 8u
#define LY 16
#define TM 12
#include "conv_igemm.glsl"
