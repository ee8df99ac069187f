# snvc-synth: synthetic stereo driving scenes in the KITTI object layout (issue 5).
# The generator lives in the static library snvc_synth so that tests/synth can call it in-process.
file(GLOB SNVC_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SNVC_SYNTH_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(snvc_synth STATIC ${SNVC_SYNTH_SOURCES})
target_include_directories(snvc_synth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(snvc_synth PUBLIC snvc_engine)
target_compile_options(snvc_synth PRIVATE ${SNVC_WARNINGS})

add_executable(snvc-synth ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(snvc-synth PRIVATE snvc_synth)
target_compile_options(snvc-synth PRIVATE ${SNVC_WARNINGS})
# tests/synth links snvc_synth and gets SNVC_SYNTH_EXE through the top-level test-area hook.
