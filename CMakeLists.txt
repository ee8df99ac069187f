cmake_minimum_required(VERSION 3.25)
project(snvc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SNVC_WERROR "Treat warnings in snvc's own code as errors" ON)
# -Wno-restrict: GCC 12 false positive in std::string operator+ (GCC bug 105651).
set(SNVC_WARNINGS -Wall -Wextra -Wpedantic -Wno-missing-field-initializers -Wno-restrict)
if(SNVC_WERROR)
  list(APPEND SNVC_WARNINGS -Werror)
endif()

find_package(Vulkan REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

include(cmake/EmbedShaders.cmake)

# Shaders: every shaders/*.comp becomes an embedded SPIR-V blob (engine/vk/shader_registry).
file(GLOB SNVC_SHADERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/shaders/*.comp)
file(GLOB SNVC_SHADER_INCLUDES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/shaders/*.glsl)
snvc_embed_shaders(SNVC_SHADER_SOURCES "${SNVC_SHADERS}" "${SNVC_SHADER_INCLUDES}")

# The library: every engine/**/*.cpp.
file(GLOB_RECURSE SNVC_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/*.cpp)
add_library(snvc_engine STATIC ${SNVC_ENGINE_SOURCES} ${SNVC_SHADER_SOURCES})
target_include_directories(snvc_engine PUBLIC ${CMAKE_SOURCE_DIR}/include PRIVATE ${CMAKE_SOURCE_DIR}/engine
                           ${CMAKE_BINARY_DIR}/shaders_gen)
target_link_libraries(snvc_engine PUBLIC Vulkan::Vulkan Eigen3::Eigen ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
target_compile_options(snvc_engine PRIVATE ${SNVC_WARNINGS})

# The command-line program: tools/snvc/*.cpp; each cmd_*.cpp registers one subcommand.
file(GLOB SNVC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/snvc/*.cpp)
add_executable(snvc ${SNVC_CLI_SOURCES})
target_link_libraries(snvc PRIVATE snvc_engine)
target_compile_options(snvc PRIVATE ${SNVC_WARNINGS})

# Further C++ tools with their own CMakeLists (tools/<name>/CMakeLists.txt).
file(GLOB SNVC_TOOL_DIRS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/*/CMakeLists.txt)
foreach(tool_cmake ${SNVC_TOOL_DIRS})
  get_filename_component(tool_dir ${tool_cmake} DIRECTORY)
  add_subdirectory(${tool_dir})
endforeach()

# Tests: one GoogleTest executable per tests/<area>/ folder.
enable_testing()
include(GoogleTest)
file(GLOB SNVC_TEST_AREAS LIST_DIRECTORIES true ${CMAKE_SOURCE_DIR}/tests/*)
foreach(area_dir ${SNVC_TEST_AREAS})
  if(IS_DIRECTORY ${area_dir})
    get_filename_component(area ${area_dir} NAME)
    file(GLOB area_sources CONFIGURE_DEPENDS ${area_dir}/*.cpp)
    if(area_sources)
      add_executable(snvc_tests_${area} ${area_sources} ${CMAKE_SOURCE_DIR}/tests/common/test_main.cpp)
      target_link_libraries(snvc_tests_${area} PRIVATE snvc_engine GTest::gtest)
      target_include_directories(snvc_tests_${area} PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/engine)
      target_compile_options(snvc_tests_${area} PRIVATE ${SNVC_WARNINGS})
      target_compile_definitions(snvc_tests_${area} PRIVATE SNVC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
      gtest_discover_tests(snvc_tests_${area} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${area})
    endif()
  endif()
endforeach()

# Python tests (tools/ reference model, converter, fixtures): every tests/python/test_*.py, run with Debian's
# /usr/bin/python3 (python3-torch, python3-numpy); label "python".
find_program(SNVC_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
file(GLOB SNVC_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/python/test_*.py)
foreach(py ${SNVC_PY_TESTS})
  get_filename_component(stem ${py} NAME_WE)
  add_test(NAME python.${stem} COMMAND ${SNVC_PYTHON} -m unittest -v ${stem}
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/tests/python)
  set_tests_properties(python.${stem} PROPERTIES LABELS python ENVIRONMENT
                       "PYTHONPATH=${CMAKE_SOURCE_DIR}/tools;SNVC_BUILD_DIR=${CMAKE_BINARY_DIR}")
endforeach()
