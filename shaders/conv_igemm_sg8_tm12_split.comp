#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution, 8-lane subgroups split in two halves (few output channels), 12 positions per
// tile (body: conv_igemm.glsl).
#define SG_INT 8
#define SG 8u
#define LY 16
#define TM 12
#define SPLIT
#include "conv_igemm.glsl"
