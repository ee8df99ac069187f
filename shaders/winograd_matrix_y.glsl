// The transform matrix along y of a two-axis Winograd dispatch (engine/ops/conv_winograd.cpp), as winograd_matrix.glsl
// is along x: BT_y [ALPHA_Y][ALPHA_Y] or AT_y [M_Y][ALPHA_Y], row-major, float bits at constant ids WMATY_ID .. WMATY_ID
// + 63 (ALPHA_Y <= 8); WMATY_ARRAY in main(), WMATY indexed only in unrolled loops. A transform along x only passes
// the 1 x 1 identity (ALPHA_Y = M_Y = 1).
layout(constant_id = WMATY_ID + 0) const float WMATY_0 = 1.0;
layout(constant_id = WMATY_ID + 1) const float WMATY_1 = 0.0;
layout(constant_id = WMATY_ID + 2) const float WMATY_2 = 0.0;
layout(constant_id = WMATY_ID + 3) const float WMATY_3 = 0.0;
layout(constant_id = WMATY_ID + 4) const float WMATY_4 = 0.0;
layout(constant_id = WMATY_ID + 5) const float WMATY_5 = 0.0;
layout(constant_id = WMATY_ID + 6) const float WMATY_6 = 0.0;
layout(constant_id = WMATY_ID + 7) const float WMATY_7 = 0.0;
layout(constant_id = WMATY_ID + 8) const float WMATY_8 = 0.0;
layout(constant_id = WMATY_ID + 9) const float WMATY_9 = 0.0;
layout(constant_id = WMATY_ID + 10) const float WMATY_10 = 0.0;
layout(constant_id = WMATY_ID + 11) const float WMATY_11 = 0.0;
layout(constant_id = WMATY_ID + 12) const float WMATY_12 = 0.0;
layout(constant_id = WMATY_ID + 13) const float WMATY_13 = 0.0;
layout(constant_id = WMATY_ID + 14) const float WMATY_14 = 0.0;
layout(constant_id = WMATY_ID + 15) const float WMATY_15 = 0.0;
layout(constant_id = WMATY_ID + 16) const float WMATY_16 = 0.0;
layout(constant_id = WMATY_ID + 17) const float WMATY_17 = 0.0;
layout(constant_id = WMATY_ID + 18) const float WMATY_18 = 0.0;
layout(constant_id = WMATY_ID + 19) const float WMATY_19 = 0.0;
layout(constant_id = WMATY_ID + 20) const float WMATY_20 = 0.0;
layout(constant_id = WMATY_ID + 21) const float WMATY_21 = 0.0;
layout(constant_id = WMATY_ID + 22) const float WMATY_22 = 0.0;
layout(constant_id = WMATY_ID + 23) const float WMATY_23 = 0.0;
layout(constant_id = WMATY_ID + 24) const float WMATY_24 = 0.0;
layout(constant_id = WMATY_ID + 25) const float WMATY_25 = 0.0;
layout(constant_id = WMATY_ID + 26) const float WMATY_26 = 0.0;
layout(constant_id = WMATY_ID + 27) const float WMATY_27 = 0.0;
layout(constant_id = WMATY_ID + 28) const float WMATY_28 = 0.0;
layout(constant_id = WMATY_ID + 29) const float WMATY_29 = 0.0;
layout(constant_id = WMATY_ID + 30) const float WMATY_30 = 0.0;
layout(constant_id = WMATY_ID + 31) const float WMATY_31 = 0.0;
layout(constant_id = WMATY_ID + 32) const float WMATY_32 = 0.0;
layout(constant_id = WMATY_ID + 33) const float WMATY_33 = 0.0;
layout(constant_id = WMATY_ID + 34) const float WMATY_34 = 0.0;
layout(constant_id = WMATY_ID + 35) const float WMATY_35 = 0.0;
layout(constant_id = WMATY_ID + 36) const float WMATY_36 = 0.0;
layout(constant_id = WMATY_ID + 37) const float WMATY_37 = 0.0;
layout(constant_id = WMATY_ID + 38) const float WMATY_38 = 0.0;
layout(constant_id = WMATY_ID + 39) const float WMATY_39 = 0.0;
layout(constant_id = WMATY_ID + 40) const float WMATY_40 = 0.0;
layout(constant_id = WMATY_ID + 41) const float WMATY_41 = 0.0;
layout(constant_id = WMATY_ID + 42) const float WMATY_42 = 0.0;
layout(constant_id = WMATY_ID + 43) const float WMATY_43 = 0.0;
layout(constant_id = WMATY_ID + 44) const float WMATY_44 = 0.0;
layout(constant_id = WMATY_ID + 45) const float WMATY_45 = 0.0;
layout(constant_id = WMATY_ID + 46) const float WMATY_46 = 0.0;
layout(constant_id = WMATY_ID + 47) const float WMATY_47 = 0.0;
layout(constant_id = WMATY_ID + 48) const float WMATY_48 = 0.0;
layout(constant_id = WMATY_ID + 49) const float WMATY_49 = 0.0;
layout(constant_id = WMATY_ID + 50) const float WMATY_50 = 0.0;
layout(constant_id = WMATY_ID + 51) const float WMATY_51 = 0.0;
layout(constant_id = WMATY_ID + 52) const float WMATY_52 = 0.0;
layout(constant_id = WMATY_ID + 53) const float WMATY_53 = 0.0;
layout(constant_id = WMATY_ID + 54) const float WMATY_54 = 0.0;
layout(constant_id = WMATY_ID + 55) const float WMATY_55 = 0.0;
layout(constant_id = WMATY_ID + 56) const float WMATY_56 = 0.0;
layout(constant_id = WMATY_ID + 57) const float WMATY_57 = 0.0;
layout(constant_id = WMATY_ID + 58) const float WMATY_58 = 0.0;
layout(constant_id = WMATY_ID + 59) const float WMATY_59 = 0.0;
layout(constant_id = WMATY_ID + 60) const float WMATY_60 = 0.0;
layout(constant_id = WMATY_ID + 61) const float WMATY_61 = 0.0;
layout(constant_id = WMATY_ID + 62) const float WMATY_62 = 0.0;
layout(constant_id = WMATY_ID + 63) const float WMATY_63 = 0.0;
#define WMATY_ARRAY const float WMATY[64] = float[64]( \
    WMATY_0, WMATY_1, WMATY_2, WMATY_3, WMATY_4, WMATY_5, WMATY_6, WMATY_7, \
    WMATY_8, WMATY_9, WMATY_10, WMATY_11, WMATY_12, WMATY_13, WMATY_14, WMATY_15, \
    WMATY_16, WMATY_17, WMATY_18, WMATY_19, WMATY_20, WMATY_21, WMATY_22, WMATY_23, \
    WMATY_24, WMATY_25, WMATY_26, WMATY_27, WMATY_28, WMATY_29, WMATY_30, WMATY_31, \
    WMATY_32, WMATY_33, WMATY_34, WMATY_35, WMATY_36, WMATY_37, WMATY_38, WMATY_39, \
    WMATY_40, WMATY_41, WMATY_42, WMATY_43, WMATY_44, WMATY_45, WMATY_46, WMATY_47, \
    WMATY_48, WMATY_49, WMATY_50, WMATY_51, WMATY_52, WMATY_53, WMATY_54, WMATY_55, \
    WMATY_56, WMATY_57, WMATY_58, WMATY_59, WMATY_60, WMATY_61, WMATY_62, WMATY_63);
