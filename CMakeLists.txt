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

# Sanitizers for everything built here (tools/setup/sanitize.sh): e.g. -DSNVC_SANITIZE=address,undefined. Any
# finding aborts the process (no recovery), so a test that triggers one fails.
set(SNVC_SANITIZE "" CACHE STRING "comma-separated -fsanitize= list for snvc's code and tests (empty: none)")
if(SNVC_SANITIZE)
  add_compile_options(-fsanitize=${SNVC_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${SNVC_SANITIZE})
endif()

find_package(Vulkan REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(nlohmann_json 3 REQUIRED)
# Tests, tools and the folder program are left out of a Python wheel build (pip install .: SKBUILD).
option(SNVC_BUILD_TESTS "Build the tests (GoogleTest), the C++ tools and the install rules of the C++ package" ON)
if(SKBUILD)
  set(SNVC_BUILD_TESTS OFF)
endif()
if(SNVC_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
# The Python module (python/): with Debian's interpreter and pybind11 (pybind11-dev), or skipped with a message.
option(SNVC_PYTHON_MODULE "Build the Python module snvc (pybind11)" ON)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)
# Debian's interpreter (python3-torch, python3-numpy) for the Python tools and tests, not a python3 earlier on PATH.
find_program(SNVC_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)

include(GNUInstallDirs)
include(cmake/EmbedShaders.cmake)

# Shaders: every shaders/*.comp becomes an embedded SPIR-V blob (engine/vk/shader_registry).
file(GLOB SNVC_SHADERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/shaders/*.comp)
file(GLOB SNVC_SHADER_INCLUDES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/shaders/*.glsl)
snvc_embed_shaders(SNVC_SHADER_SOURCES "${SNVC_SHADERS}" "${SNVC_SHADER_INCLUDES}")

# The library, in layers, one static library each; a layer links only the layers below it, so code that reaches
# past its layer fails to link (docs/architecture.md, "Layers"). Host-only layers have no Vulkan in their link.
#   host:   snvc_util <- snvc_kitti <- snvc_config (weight files, configs) <- snvc_geometry <- snvc_viz
#                        snvc_kitti <- snvc_eval;  snvc_geometry + snvc_eval <- snvc_postprocess, snvc_track (the tracker)
#   device: snvc_vk (+ embedded shaders) <- snvc_ops <- snvc_model (networks; + snvc_config)
#   top:    snvc_engine (exported as snvc::snvc): V's batcher and the public API (snvc/snvc.hpp: Refiner, Detector)
function(snvc_layer name)
  cmake_parse_arguments(L "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${L_SOURCES})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                             PRIVATE ${CMAKE_SOURCE_DIR}/engine)
  target_link_libraries(${name} PUBLIC ${L_DEPS})
  target_compile_options(${name} PRIVATE ${SNVC_WARNINGS})
  # Position-independent: the Python extension links them into a shared object.
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  set(SNVC_LAYERS ${SNVC_LAYERS} ${name} PARENT_SCOPE)
endfunction()
macro(snvc_sources var)
  set(${var})
  foreach(f ${ARGN})
    list(APPEND ${var} ${CMAKE_SOURCE_DIR}/engine/${f})
  endforeach()
endmacro()
file(GLOB SNVC_UTIL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/util/*.cpp)
file(GLOB SNVC_KITTI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/kitti/*.cpp)
file(GLOB SNVC_GEOMETRY_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/geometry/*.cpp)
file(GLOB SNVC_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/eval/*.cpp)
file(GLOB SNVC_VIZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/viz/*.cpp)
file(GLOB SNVC_TRACK_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/track/*.cpp)
file(GLOB SNVC_VK_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/vk/*.cpp)
file(GLOB SNVC_OPS_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/ops/*.cpp)
# The pipelines' host-side arithmetic (V's registration, M's decoding and NMS, the cascade policy): host-only.
snvc_sources(SNVC_POSTPROCESS_SOURCES refine/postprocess.cpp detect/postprocess.cpp detect/cascade_policy.cpp)
file(GLOB SNVC_TOP_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/refine/*.cpp
     ${CMAKE_SOURCE_DIR}/engine/detect/*.cpp ${CMAKE_SOURCE_DIR}/engine/api/*.cpp)
list(REMOVE_ITEM SNVC_TOP_SOURCES ${SNVC_POSTPROCESS_SOURCES})
# engine/model holds both the host-only weight-file readers and the device networks.
snvc_sources(SNVC_CONFIG_SOURCES model/config.cpp model/main_config.cpp model/safetensors.cpp model/weight_file.cpp)
snvc_sources(SNVC_MODEL_SOURCES model/graph.cpp model/main_net.cpp model/vernier_net.cpp model/weights.cpp)
snvc_layer(snvc_util SOURCES ${SNVC_UTIL_SOURCES} DEPS ${OpenCV_LIBS})
snvc_layer(snvc_kitti SOURCES ${SNVC_KITTI_SOURCES} DEPS snvc_util Eigen3::Eigen)
snvc_layer(snvc_config SOURCES ${SNVC_CONFIG_SOURCES} DEPS snvc_util nlohmann_json::nlohmann_json)
snvc_layer(snvc_geometry SOURCES ${SNVC_GEOMETRY_SOURCES} DEPS snvc_kitti snvc_config)
snvc_layer(snvc_eval SOURCES ${SNVC_EVAL_SOURCES} DEPS snvc_kitti)
snvc_layer(snvc_viz SOURCES ${SNVC_VIZ_SOURCES} DEPS snvc_geometry)
snvc_layer(snvc_postprocess SOURCES ${SNVC_POSTPROCESS_SOURCES} DEPS snvc_geometry snvc_eval)
snvc_layer(snvc_track SOURCES ${SNVC_TRACK_SOURCES} DEPS snvc_geometry snvc_eval)
snvc_layer(snvc_vk SOURCES ${SNVC_VK_SOURCES} ${SNVC_SHADER_SOURCES} DEPS Vulkan::Vulkan snvc_util)
target_include_directories(snvc_vk PRIVATE ${CMAKE_BINARY_DIR}/shaders_gen)
snvc_layer(snvc_ops SOURCES ${SNVC_OPS_SOURCES} DEPS snvc_vk Eigen3::Eigen)
snvc_layer(snvc_model SOURCES ${SNVC_MODEL_SOURCES} DEPS snvc_ops snvc_config)
snvc_layer(snvc_engine SOURCES ${SNVC_TOP_SOURCES} DEPS snvc_model snvc_postprocess snvc_viz snvc_track)
# Every engine source in exactly one layer: a new folder must be given one.
file(GLOB_RECURSE SNVC_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/*.cpp)
foreach(f ${SNVC_ENGINE_SOURCES})
  set(hits 0)
  foreach(layer ${SNVC_LAYERS})
    get_target_property(srcs ${layer} SOURCES)
    if(f IN_LIST srcs)
      math(EXPR hits "${hits} + 1")
    endif()
  endforeach()
  if(NOT hits EQUAL 1)
    message(FATAL_ERROR "${f} is in ${hits} library layers (CMakeLists.txt, snvc_layer): give it exactly one")
  endif()
endforeach()

if(SNVC_PYTHON_MODULE)
  if(NOT SKBUILD)
    set(Python_EXECUTABLE ${SNVC_PYTHON})
  endif()
  find_package(Python COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG)
  if(pybind11_FOUND AND Python_FOUND)
    add_subdirectory(python)
  else()
    message(WARNING "snvc: no pybind11 (apt-get install pybind11-dev python3-dev): the Python module is not built")
  endif()
endif()
if(NOT SNVC_BUILD_TESTS)
  return()
endif()

# The command-line program: tools/snvc/*.cpp; each cmd_*.cpp registers one subcommand. The folder pipelines it runs
# (KITTI-layout folders in, label files and pictures out: tools/snvc/folders/) are users of the library, not part
# of it; a static library of their own so that the refine and detect tests can call them.
file(GLOB SNVC_FOLDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/snvc/folders/*.cpp)
add_library(snvc_folders STATIC ${SNVC_FOLDER_SOURCES})
target_include_directories(snvc_folders PUBLIC ${CMAKE_SOURCE_DIR}/tools/snvc PRIVATE ${CMAKE_SOURCE_DIR}/engine)
target_link_libraries(snvc_folders PUBLIC snvc_engine)
target_compile_options(snvc_folders PRIVATE ${SNVC_WARNINGS})
file(GLOB SNVC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/snvc/*.cpp)
add_executable(snvc ${SNVC_CLI_SOURCES})
target_link_libraries(snvc PRIVATE snvc_folders)
target_compile_options(snvc PRIVATE ${SNVC_WARNINGS})
# The shipped files (weights, the cascade policy, the bench sample): found in the installed share/snvc/ or, for a
# program in the build tree, in this source tree (tools/snvc/shipped_files.hpp).
target_compile_definitions(snvc PRIVATE SNVC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

enable_testing()

# Further C++ tools with their own CMakeLists (tools/<name>/CMakeLists.txt).
file(GLOB SNVC_TOOL_DIRS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/*/CMakeLists.txt)
foreach(tool_cmake ${SNVC_TOOL_DIRS})
  get_filename_component(tool_dir ${tool_cmake} DIRECTORY)
  add_subdirectory(${tool_dir})
endforeach()

# Install (cmake --install build --prefix P): headers, the library as the CMake package snvc (snvc::snvc) and a
# pkg-config file, the programs, and the shipped files under P/share/snvc (weights with their manifests and the
# cascade policy; the bundled sample for snvc bench model).
set_target_properties(snvc_engine PROPERTIES EXPORT_NAME snvc)
install(TARGETS ${SNVC_LAYERS} EXPORT snvcTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/include/snvc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS snvc snvc-synth RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/weights/ DESTINATION ${CMAKE_INSTALL_DATADIR}/snvc/weights
        FILES_MATCHING PATTERN "*.safetensors" PATTERN "*.json" PATTERN "README.md" PATTERN "validation" EXCLUDE)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/tests/data/sample/ DESTINATION ${CMAKE_INSTALL_DATADIR}/snvc/sample)
install(EXPORT snvcTargets NAMESPACE snvc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/snvc)
include(CMakePackageConfigHelpers)
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/snvcConfig.cmake.in ${CMAKE_BINARY_DIR}/snvcConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/snvc PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/snvcConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/snvcConfig.cmake ${CMAKE_BINARY_DIR}/snvcConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/snvc)
file(RELATIVE_PATH SNVC_PC_TO_PREFIX "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
configure_file(${CMAKE_SOURCE_DIR}/cmake/snvc.pc.in ${CMAKE_BINARY_DIR}/snvc.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/snvc.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# Tests: one GoogleTest executable per tests/<area>/ folder.
include(GoogleTest)
file(GLOB SNVC_TEST_AREAS LIST_DIRECTORIES true ${CMAKE_SOURCE_DIR}/tests/*)
foreach(area_dir ${SNVC_TEST_AREAS})
  get_filename_component(area_name ${area_dir} NAME)
  # tests/consumer is a separate project built against an installed snvc (tools/setup/consumer_test.sh)
  if(IS_DIRECTORY ${area_dir} AND NOT area_name STREQUAL "common" AND NOT area_name STREQUAL "consumer")
    get_filename_component(area ${area_dir} NAME)
    file(GLOB area_sources CONFIGURE_DEPENDS ${area_dir}/*.cpp)
    if(area_sources)
      add_executable(snvc_tests_${area} ${area_sources} ${CMAKE_SOURCE_DIR}/tests/common/test_main.cpp)
      # Host-only areas link only their layer (no Vulkan): a test that needs more is in the wrong area. The
      # geometry tests check the crops and grids with the registration that maps back (snvc_postprocess).
      if(area STREQUAL "util" OR area STREQUAL "kitti" OR area STREQUAL "eval")
        target_link_libraries(snvc_tests_${area} PRIVATE snvc_${area} GTest::gtest)
      elseif(area STREQUAL "geometry")
        target_link_libraries(snvc_tests_${area} PRIVATE snvc_postprocess GTest::gtest)
      else()
        target_link_libraries(snvc_tests_${area} PRIVATE snvc_engine GTest::gtest)
      endif()
      target_include_directories(snvc_tests_${area} PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/engine)
      target_compile_options(snvc_tests_${area} PRIVATE ${SNVC_WARNINGS})
      target_compile_definitions(snvc_tests_${area} PRIVATE SNVC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
      # A tool under tools/<area>/ may provide a library snvc_<area> and a program snvc-<area> for its tests.
      if(TARGET snvc_${area})
        target_link_libraries(snvc_tests_${area} PRIVATE snvc_${area})
      endif()
      if(TARGET snvc-${area})
        string(TOUPPER ${area} area_upper)
        target_compile_definitions(snvc_tests_${area} PRIVATE SNVC_${area_upper}_EXE="$<TARGET_FILE:snvc-${area}>")
        add_dependencies(snvc_tests_${area} snvc-${area})
      endif()
      if(area STREQUAL "model" OR area STREQUAL "refine" OR area STREQUAL "detect")
        # Parity fixtures are generated by the PyTorch reference (too big to commit; checked against the
        # committed manifest): a ctest fixture step before the model tests (and the refine and detect tests, which
        # run snvc refine with the tiny_bn and the cascade with the vs_tiny random weights).
        gtest_discover_tests(snvc_tests_${area} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${area}
                             FIXTURES_REQUIRED parity_fixtures ENVIRONMENT SNVC_FIXTURE_DIR=${CMAKE_BINARY_DIR}/fixtures)
      elseif(area STREQUAL "slow")
        gtest_discover_tests(snvc_tests_${area} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS slow TIMEOUT 3600
                             FIXTURES_REQUIRED paper_fixture ENVIRONMENT SNVC_FIXTURE_DIR=${CMAKE_BINARY_DIR}/fixtures_slow)
      else()
        gtest_discover_tests(snvc_tests_${area} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${area})
      endif()
    endif()
  endif()
endforeach()

# The conv suites again with the kernels that exchange through shared memory (the shuffle kernels are what
# lavapipe runs by default; the shared ones are for devices whose subgroups those cannot use).
add_test(NAME ops.conv_suite_shared_exchange
         COMMAND snvc_tests_ops --gtest_filter=Conv.*:ConvWinograd.*:GridSamplePacked.*)
set_tests_properties(ops.conv_suite_shared_exchange PROPERTIES LABELS ops TIMEOUT 900
                     ENVIRONMENT SNVC_CONV_EXCHANGE=shared)

add_test(NAME model.parity_fixtures
         COMMAND ${SNVC_PYTHON} ${CMAKE_SOURCE_DIR}/tools/make_parity_fixtures.py --ensure --out ${CMAKE_BINARY_DIR}/fixtures)
set_tests_properties(model.parity_fixtures PROPERTIES FIXTURES_SETUP parity_fixtures LABELS model TIMEOUT 600)
# The main-scale network M's fixtures (tools/make_main_fixtures.py, manifest tests/main/fixtures/manifest.json), into
# the same folder: part of the same ctest fixture.
add_test(NAME model.main_fixtures
         COMMAND ${SNVC_PYTHON} ${CMAKE_SOURCE_DIR}/tools/make_main_fixtures.py --ensure --out ${CMAKE_BINARY_DIR}/fixtures)
set_tests_properties(model.main_fixtures PROPERTIES FIXTURES_SETUP parity_fixtures LABELS model TIMEOUT 600)
add_test(NAME slow.paper_fixture
         COMMAND ${SNVC_PYTHON} ${CMAKE_SOURCE_DIR}/tools/make_parity_fixtures.py --cases paper_bn --out ${CMAKE_BINARY_DIR}/fixtures_slow)
set_tests_properties(slow.paper_fixture PROPERTIES FIXTURES_SETUP paper_fixture LABELS slow TIMEOUT 3600)

# Python tests (tools/ reference model, converter, fixtures): every tests/python/test_*.py, run with Debian's
# /usr/bin/python3 (python3-torch, python3-numpy); label "python".
file(GLOB SNVC_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/python/test_*.py)
foreach(py ${SNVC_PY_TESTS})
  get_filename_component(stem ${py} NAME_WE)
  add_test(NAME python.${stem} COMMAND ${SNVC_PYTHON} -m unittest -v ${stem}
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}/tests/python)
  set_tests_properties(python.${stem} PROPERTIES LABELS python ENVIRONMENT
                       "PYTHONPATH=${CMAKE_SOURCE_DIR}/tools;SNVC_BUILD_DIR=${CMAKE_BINARY_DIR}")
endforeach()
# test_fixtures reads the fixture step's files (build/fixtures) instead of generating them a second time.
set_tests_properties(python.test_fixtures PROPERTIES FIXTURES_REQUIRED parity_fixtures)

# The install and the CMake package: cmake --install into a fresh prefix, tests/consumer built against it and run.
add_test(NAME install.consumer COMMAND bash ${CMAKE_SOURCE_DIR}/tools/setup/consumer_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(install.consumer PROPERTIES LABELS install TIMEOUT 900)
