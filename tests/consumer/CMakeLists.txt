# A project that uses an installed snvc (tools/setup/consumer_test.sh builds it against `cmake --install` output).
cmake_minimum_required(VERSION 3.25)
project(snvc_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(snvc CONFIG REQUIRED)
add_executable(refine_one refine_one.cpp)
target_link_libraries(refine_one PRIVATE snvc::snvc)
target_compile_definitions(refine_one PRIVATE SNVC_WEIGHTS_DIR="${SNVC_WEIGHTS_DIR}")
