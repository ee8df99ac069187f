#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution for at most 4 output channels, 32-lane subgroups whose lanes split K, 8 positions
// per tile (body: conv_igemm.glsl).
#define SG_INT 32
#define SG 32u
#define LY 4
#define TM 8
#define SUMK
#include "conv_igemm.glsl"
