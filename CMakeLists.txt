cmake_minimum_required(VERSION 3.22)
project(facecap VERSION 0.1.0 LANGUAGES CXX)

# facecap: video-based facial performance capture and feature-point selection.
# One library per module folder (core -> capture -> reconstruct -> landmarks -> select -> animate),
# one executable in app/, tests mirror the modules, benchmarks are off the default test run.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FACECAP_WERROR "Treat compiler warnings as errors" OFF)
option(FACECAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FACECAP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FACECAP_BUILD_BENCHMARKS "Build benchmarks/ (needs CGAL)" ON)

add_library(facecap_warnings INTERFACE)
# maybe-uninitialized fires inside Eigen when OpenMesh stores Eigen vectors (a known false positive).
target_compile_options(facecap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-deprecated-copy
  -Wno-maybe-uninitialized)
if(FACECAP_WERROR)
  target_compile_options(facecap_warnings INTERFACE -Werror)
endif()
if(FACECAP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(TBB REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)

add_subdirectory(core)
add_subdirectory(capture)
add_subdirectory(reconstruct)
add_subdirectory(landmarks)
add_subdirectory(select)
add_subdirectory(animate)
add_subdirectory(app)

if(FACECAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(FACECAP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
