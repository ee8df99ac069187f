#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution for at most 4 output channels, 8-lane subgroups whose lanes split K, 12 positions
// per tile (body: conv_igemm.glsl).
#define SG_INT 8
#define SG 8u
#define LY 16
#define TM 12
#define SUMK
#include "conv_igemm.glsl"
