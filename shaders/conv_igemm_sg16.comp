#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution for devices running 16-lane subgroups (body: conv_igemm.glsl).
#define SG_INT 16
#define SG 16u
#define LY 8
#include "conv_igemm.glsl"
