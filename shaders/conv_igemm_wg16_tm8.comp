#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution, rows of 16 lanes exchanging through shared memory (any device subgroup size),
// 8 output positions per tile (body: conv_igemm.glsl).
#define XSHARED
#define SG_INT 16
#define SG 16u
#define LY 8
#define TM 8
#include "conv_igemm.glsl"
