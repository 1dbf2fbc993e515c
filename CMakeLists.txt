# KABouM — Knowledge-level Action and Bounding geometry Motion planner.
# One library target per module folder; dependencies point one way (docs/design.md; the
# rule is .ci/modules.txt):  common <- geometry <- tamp <- server, client
#                            common <- planner  <- tamp (the planner: no geometry)
#                            common <- protocol <- server, client, drivers
cmake_minimum_required(VERSION 3.25)
project(kaboum VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(KABOUM_BUILD_TESTS "Build unit and integration tests" ON)
option(KABOUM_BUILD_BENCHMARKS "Build Google Benchmarks under tests/bench" ON)
option(KABOUM_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(KABOUM_WERROR "Treat warnings as errors" OFF)
option(KABOUM_SANITIZE "Build with AddressSanitizer + UBSan" OFF)
option(KABOUM_TSAN "Build with ThreadSanitizer (not with KABOUM_SANITIZE)" OFF)
if(KABOUM_SANITIZE AND KABOUM_TSAN)
  message(FATAL_ERROR "KABOUM_SANITIZE (ASan + UBSan) and KABOUM_TSAN cannot be combined: "
                      "configure one preset each (asan, tsan)")
endif()

find_program(KABOUM_CCACHE ccache)
if(KABOUM_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${KABOUM_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${KABOUM_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(KaboumCompiler)
include(KaboumDependencies)
include(GNUInstallDirs)

add_subdirectory(common)
add_subdirectory(view)
add_subdirectory(geometry)
add_subdirectory(planner)
add_subdirectory(tamp)
add_subdirectory(protocol)
add_subdirectory(drivers)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(deploy)
add_subdirectory(web)

if(KABOUM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
