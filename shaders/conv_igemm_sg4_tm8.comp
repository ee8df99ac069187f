#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution, 4-lane subgroups (lavapipe on 128-bit vectors: LP_NATIVE_VECTOR_WIDTH=128, CPUs
// without AVX), 8 output positions per tile (body: conv_igemm.glsl). No split variant: a half would be 2 lanes.
#define SG_INT 4
#define SG 4u
#define LY 32
#define TM 8
#include "conv_igemm.glsl"
