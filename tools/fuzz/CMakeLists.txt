# Fuzz targets (libFuzzer entry points, one file each) and their replay over the committed corpus: a ctest step
# per target (label fuzz) built with the normal compiler, so CI replays every corpus file in seconds.
# Fuzzing itself: tools/fuzz/run.sh TARGET SECONDS (clang, -fsanitize=fuzzer,address,undefined).
foreach(target safetensors label calib image_crop)
  add_executable(snvc-fuzz-replay-${target} fuzz_${target}.cpp replay_main.cpp)
  target_link_libraries(snvc-fuzz-replay-${target} PRIVATE snvc_engine)
  target_include_directories(snvc-fuzz-replay-${target} PRIVATE ${CMAKE_SOURCE_DIR}/engine)
  target_compile_options(snvc-fuzz-replay-${target} PRIVATE ${SNVC_WARNINGS})
  add_test(NAME fuzz.replay_${target}
           COMMAND snvc-fuzz-replay-${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set_tests_properties(fuzz.replay_${target} PROPERTIES LABELS fuzz TIMEOUT 120)
endforeach()
