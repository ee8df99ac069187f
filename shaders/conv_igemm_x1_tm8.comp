#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution for layers of at most 4 output channels: one lane per tile, no exchange, 8 output
// positions per tile (body: conv_igemm.glsl).
#define SG_INT 1
#define SG 1u
#define LY 128
#define TM 8
#include "conv_igemm.glsl"
