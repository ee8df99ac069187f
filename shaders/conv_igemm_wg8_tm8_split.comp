#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution, rows of 8 lanes exchanging through shared memory (any device subgroup size),
// 8 output positions per tile, two tiles per row (few output channels) (body: conv_igemm.glsl).
#define XSHARED
#define SG_INT 8
#define SG 8u
#define LY 16
#define TM 8
#define SPLIT
#include "conv_igemm.glsl"
