#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution for devices running 32-lane subgroups (body: conv_igemm.glsl).
#define SG_INT 32
#define SG 32u
#define LY 4
#include "conv_igemm.glsl"
