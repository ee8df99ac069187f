// The transform matrix of a Winograd F(M, r) dispatch as specialisation constants: engine/ops/conv_winograd.cpp
// passes BT [ALPHA][ALPHA] or AT [M][ALPHA], row-major, as float bits at constant ids WMAT_ID .. WMAT_ID + 99
// (ALPHA <= 10). After specialisation the entries are compile-time constants: their zeros and ones fold away and no
// lane fetches them (a texel-buffer fetch is a per-lane gather on lavapipe, ALPHA^2 of them per transformed tile).
// The including file defines WMAT_ID, the constant_id of entry 0, states WMAT_ARRAY in main() (a local array: glslang
// takes no global const array of specialisation constants) and indexes WMAT only in unrolled loops.
layout(constant_id = WMAT_ID + 0) const float WMAT_0 = 0.0;
layout(constant_id = WMAT_ID + 1) const float WMAT_1 = 0.0;
layout(constant_id = WMAT_ID + 2) const float WMAT_2 = 0.0;
layout(constant_id = WMAT_ID + 3) const float WMAT_3 = 0.0;
layout(constant_id = WMAT_ID + 4) const float WMAT_4 = 0.0;
layout(constant_id = WMAT_ID + 5) const float WMAT_5 = 0.0;
layout(constant_id = WMAT_ID + 6) const float WMAT_6 = 0.0;
layout(constant_id = WMAT_ID + 7) const float WMAT_7 = 0.0;
layout(constant_id = WMAT_ID + 8) const float WMAT_8 = 0.0;
layout(constant_id = WMAT_ID + 9) const float WMAT_9 = 0.0;
layout(constant_id = WMAT_ID + 10) const float WMAT_10 = 0.0;
layout(constant_id = WMAT_ID + 11) const float WMAT_11 = 0.0;
layout(constant_id = WMAT_ID + 12) const float WMAT_12 = 0.0;
layout(constant_id = WMAT_ID + 13) const float WMAT_13 = 0.0;
layout(constant_id = WMAT_ID + 14) const float WMAT_14 = 0.0;
layout(constant_id = WMAT_ID + 15) const float WMAT_15 = 0.0;
layout(constant_id = WMAT_ID + 16) const float WMAT_16 = 0.0;
layout(constant_id = WMAT_ID + 17) const float WMAT_17 = 0.0;
layout(constant_id = WMAT_ID + 18) const float WMAT_18 = 0.0;
layout(constant_id = WMAT_ID + 19) const float WMAT_19 = 0.0;
layout(constant_id = WMAT_ID + 20) const float WMAT_20 = 0.0;
layout(constant_id = WMAT_ID + 21) const float WMAT_21 = 0.0;
layout(constant_id = WMAT_ID + 22) const float WMAT_22 = 0.0;
layout(constant_id = WMAT_ID + 23) const float WMAT_23 = 0.0;
layout(constant_id = WMAT_ID + 24) const float WMAT_24 = 0.0;
layout(constant_id = WMAT_ID + 25) const float WMAT_25 = 0.0;
layout(constant_id = WMAT_ID + 26) const float WMAT_26 = 0.0;
layout(constant_id = WMAT_ID + 27) const float WMAT_27 = 0.0;
layout(constant_id = WMAT_ID + 28) const float WMAT_28 = 0.0;
layout(constant_id = WMAT_ID + 29) const float WMAT_29 = 0.0;
layout(constant_id = WMAT_ID + 30) const float WMAT_30 = 0.0;
layout(constant_id = WMAT_ID + 31) const float WMAT_31 = 0.0;
layout(constant_id = WMAT_ID + 32) const float WMAT_32 = 0.0;
layout(constant_id = WMAT_ID + 33) const float WMAT_33 = 0.0;
layout(constant_id = WMAT_ID + 34) const float WMAT_34 = 0.0;
layout(constant_id = WMAT_ID + 35) const float WMAT_35 = 0.0;
layout(constant_id = WMAT_ID + 36) const float WMAT_36 = 0.0;
layout(constant_id = WMAT_ID + 37) const float WMAT_37 = 0.0;
layout(constant_id = WMAT_ID + 38) const float WMAT_38 = 0.0;
layout(constant_id = WMAT_ID + 39) const float WMAT_39 = 0.0;
layout(constant_id = WMAT_ID + 40) const float WMAT_40 = 0.0;
layout(constant_id = WMAT_ID + 41) const float WMAT_41 = 0.0;
layout(constant_id = WMAT_ID + 42) const float WMAT_42 = 0.0;
layout(constant_id = WMAT_ID + 43) const float WMAT_43 = 0.0;
layout(constant_id = WMAT_ID + 44) const float WMAT_44 = 0.0;
layout(constant_id = WMAT_ID + 45) const float WMAT_45 = 0.0;
layout(constant_id = WMAT_ID + 46) const float WMAT_46 = 0.0;
layout(constant_id = WMAT_ID + 47) const float WMAT_47 = 0.0;
layout(constant_id = WMAT_ID + 48) const float WMAT_48 = 0.0;
layout(constant_id = WMAT_ID + 49) const float WMAT_49 = 0.0;
layout(constant_id = WMAT_ID + 50) const float WMAT_50 = 0.0;
layout(constant_id = WMAT_ID + 51) const float WMAT_51 = 0.0;
layout(constant_id = WMAT_ID + 52) const float WMAT_52 = 0.0;
layout(constant_id = WMAT_ID + 53) const float WMAT_53 = 0.0;
layout(constant_id = WMAT_ID + 54) const float WMAT_54 = 0.0;
layout(constant_id = WMAT_ID + 55) const float WMAT_55 = 0.0;
layout(constant_id = WMAT_ID + 56) const float WMAT_56 = 0.0;
layout(constant_id = WMAT_ID + 57) const float WMAT_57 = 0.0;
layout(constant_id = WMAT_ID + 58) const float WMAT_58 = 0.0;
layout(constant_id = WMAT_ID + 59) const float WMAT_59 = 0.0;
layout(constant_id = WMAT_ID + 60) const float WMAT_60 = 0.0;
layout(constant_id = WMAT_ID + 61) const float WMAT_61 = 0.0;
layout(constant_id = WMAT_ID + 62) const float WMAT_62 = 0.0;
layout(constant_id = WMAT_ID + 63) const float WMAT_63 = 0.0;
layout(constant_id = WMAT_ID + 64) const float WMAT_64 = 0.0;
layout(constant_id = WMAT_ID + 65) const float WMAT_65 = 0.0;
layout(constant_id = WMAT_ID + 66) const float WMAT_66 = 0.0;
layout(constant_id = WMAT_ID + 67) const float WMAT_67 = 0.0;
layout(constant_id = WMAT_ID + 68) const float WMAT_68 = 0.0;
layout(constant_id = WMAT_ID + 69) const float WMAT_69 = 0.0;
layout(constant_id = WMAT_ID + 70) const float WMAT_70 = 0.0;
layout(constant_id = WMAT_ID + 71) const float WMAT_71 = 0.0;
layout(constant_id = WMAT_ID + 72) const float WMAT_72 = 0.0;
layout(constant_id = WMAT_ID + 73) const float WMAT_73 = 0.0;
layout(constant_id = WMAT_ID + 74) const float WMAT_74 = 0.0;
layout(constant_id = WMAT_ID + 75) const float WMAT_75 = 0.0;
layout(constant_id = WMAT_ID + 76) const float WMAT_76 = 0.0;
layout(constant_id = WMAT_ID + 77) const float WMAT_77 = 0.0;
layout(constant_id = WMAT_ID + 78) const float WMAT_78 = 0.0;
layout(constant_id = WMAT_ID + 79) const float WMAT_79 = 0.0;
layout(constant_id = WMAT_ID + 80) const float WMAT_80 = 0.0;
layout(constant_id = WMAT_ID + 81) const float WMAT_81 = 0.0;
layout(constant_id = WMAT_ID + 82) const float WMAT_82 = 0.0;
layout(constant_id = WMAT_ID + 83) const float WMAT_83 = 0.0;
layout(constant_id = WMAT_ID + 84) const float WMAT_84 = 0.0;
layout(constant_id = WMAT_ID + 85) const float WMAT_85 = 0.0;
layout(constant_id = WMAT_ID + 86) const float WMAT_86 = 0.0;
layout(constant_id = WMAT_ID + 87) const float WMAT_87 = 0.0;
layout(constant_id = WMAT_ID + 88) const float WMAT_88 = 0.0;
layout(constant_id = WMAT_ID + 89) const float WMAT_89 = 0.0;
layout(constant_id = WMAT_ID + 90) const float WMAT_90 = 0.0;
layout(constant_id = WMAT_ID + 91) const float WMAT_91 = 0.0;
layout(constant_id = WMAT_ID + 92) const float WMAT_92 = 0.0;
layout(constant_id = WMAT_ID + 93) const float WMAT_93 = 0.0;
layout(constant_id = WMAT_ID + 94) const float WMAT_94 = 0.0;
layout(constant_id = WMAT_ID + 95) const float WMAT_95 = 0.0;
layout(constant_id = WMAT_ID + 96) const float WMAT_96 = 0.0;
layout(constant_id = WMAT_ID + 97) const float WMAT_97 = 0.0;
layout(constant_id = WMAT_ID + 98) const float WMAT_98 = 0.0;
layout(constant_id = WMAT_ID + 99) const float WMAT_99 = 0.0;
#define WMAT_ARRAY const float WMAT[100] = float[100]( \
    WMAT_0, WMAT_1, WMAT_2, WMAT_3, WMAT_4, WMAT_5, WMAT_6, WMAT_7, WMAT_8, WMAT_9, \
    WMAT_10, WMAT_11, WMAT_12, WMAT_13, WMAT_14, WMAT_15, WMAT_16, WMAT_17, WMAT_18, WMAT_19, \
    WMAT_20, WMAT_21, WMAT_22, WMAT_23, WMAT_24, WMAT_25, WMAT_26, WMAT_27, WMAT_28, WMAT_29, \
    WMAT_30, WMAT_31, WMAT_32, WMAT_33, WMAT_34, WMAT_35, WMAT_36, WMAT_37, WMAT_38, WMAT_39, \
    WMAT_40, WMAT_41, WMAT_42, WMAT_43, WMAT_44, WMAT_45, WMAT_46, WMAT_47, WMAT_48, WMAT_49, \
    WMAT_50, WMAT_51, WMAT_52, WMAT_53, WMAT_54, WMAT_55, WMAT_56, WMAT_57, WMAT_58, WMAT_59, \
    WMAT_60, WMAT_61, WMAT_62, WMAT_63, WMAT_64, WMAT_65, WMAT_66, WMAT_67, WMAT_68, WMAT_69, \
    WMAT_70, WMAT_71, WMAT_72, WMAT_73, WMAT_74, WMAT_75, WMAT_76, WMAT_77, WMAT_78, WMAT_79, \
    WMAT_80, WMAT_81, WMAT_82, WMAT_83, WMAT_84, WMAT_85, WMAT_86, WMAT_87, WMAT_88, WMAT_89, \
    WMAT_90, WMAT_91, WMAT_92, WMAT_93, WMAT_94, WMAT_95, WMAT_96, WMAT_97, WMAT_98, WMAT_99);
