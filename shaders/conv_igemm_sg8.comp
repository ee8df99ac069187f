#version 450
#extension GL_GOOGLE_include_directive : require
// Implicit-GEMM convolution for devices running 8-lane subgroups (body: conv_igemm.glsl).
#define SG_INT 8
#define SG 8u
#define LY 16
#include "conv_igemm.glsl"
