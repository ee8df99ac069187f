# snvc-kit: the `snvc devices` and `snvc bench` commands without image decoding, for the GPU benchmark kit
# (tools/device/README.md): it links the engine's device layers and no OpenCV, so that it runs on a machine that
# has a Vulkan driver but none of this project's libraries.
add_executable(snvc-kit ${CMAKE_SOURCE_DIR}/tools/snvc/main.cpp ${CMAKE_SOURCE_DIR}/tools/snvc/cmd_bench.cpp
                        ${CMAKE_SOURCE_DIR}/tools/snvc/cmd_devices.cpp ${CMAKE_SOURCE_DIR}/tools/snvc/shipped_files.cpp
                        bench_inputs_none.cpp)
target_include_directories(snvc-kit PRIVATE ${CMAKE_SOURCE_DIR}/tools/snvc)
target_link_libraries(snvc-kit PRIVATE snvc_model)
target_compile_options(snvc-kit PRIVATE ${SNVC_WARNINGS})
target_compile_definitions(snvc-kit PRIVATE SNVC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The kit's scripts, against lavapipe: build the kit from this build and run the quick benchmark (the op tests, tiny
# batches 1 and 16 from the saved inputs, the PyTorch reference on the CPU where there is no CUDA).
add_test(NAME device.gpu_bench
         COMMAND bash -c "SKIP_BUILD=1 BUILD='${CMAKE_BINARY_DIR}' bash tools/device/build_kit.sh '${CMAKE_BINARY_DIR}/gpu-kit' && PYTHON='${SNVC_PYTHON}' OUT='${CMAKE_BINARY_DIR}/gpu-kit/results' bash tools/device/gpu_bench.sh --quick '${CMAKE_BINARY_DIR}/gpu-kit'"
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(device.gpu_bench PROPERTIES LABELS device TIMEOUT 900)
