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

# The test executable snvc_tests_synth is created by the top-level CMakeLists after the tools; link it to the
# generator library (and tell it where the CLI is) once the top-level directory has been processed.
function(snvc_synth_link_tests)
  if(TARGET snvc_tests_synth)
    target_link_libraries(snvc_tests_synth PRIVATE snvc_synth)
    target_compile_definitions(snvc_tests_synth PRIVATE SNVC_SYNTH_EXE="$<TARGET_FILE:snvc-synth>")
    add_dependencies(snvc_tests_synth snvc-synth)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL snvc_synth_link_tests)
