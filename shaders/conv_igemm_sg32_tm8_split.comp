#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution, 32-lane subgroups split in two halves (few output channels), 8 positions per
// tile (body: conv_igemm.glsl).
#define SG_INT 32
#define SG 32u
#define LY 4
#define TM 8
#define SPLIT
#include "conv_igemm.glsl"
