cmake_minimum_required(VERSION 3.25)
project(mpsfx VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# -O2 without -ffast-math: results must be reproducible and NaN checks must work.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

option(MPSFX_BUILD_TESTS "Build the tests" ON)
option(MPSFX_BUILD_BENCH "Build the benchmarks" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(Dependencies)
include(CodeIdentity)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# Layers, bottom-up: sim <- surface <- render <- app. A lower layer never links a higher one.
add_subdirectory(sim)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/surface/CMakeLists.txt)
  add_subdirectory(surface)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/render/CMakeLists.txt)
  add_subdirectory(render)
endif()
add_subdirectory(app)

if(MPSFX_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MPSFX_BUILD_BENCH)
  add_subdirectory(bench)
endif()
