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
# The libFuzzer targets of tests/fuzz/ (clang; scripts/fuzz.sh configures build-fuzz with them and
# the sanitizer flags).
option(FACECAP_FUZZ "Build the libFuzzer targets (clang only)" OFF)

add_library(facecap_warnings INTERFACE)
target_compile_options(facecap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-deprecated-copy)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # maybe-uninitialized fires inside Eigen when OpenMesh stores Eigen vectors (a known false
  # positive); gcc only (clang, for the fuzz build, has no such warning).
  target_compile_options(facecap_warnings INTERFACE -Wno-maybe-uninitialized)
endif()
if(FACECAP_WERROR)
  target_compile_options(facecap_warnings INTERFACE -Werror)
endif()
if(FACECAP_SANITIZE)
  # Every UBSan finding is fatal (the default only prints and goes on): scripts/sanitize.sh.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

# Reference BLAS and LAPACK for every facecap binary, whatever the machine's alternatives say.
# Debian prefers ATLAS once colmap or libceres3 pull it in, and with ATLAS cv::calibrateCamera
# (LAPACK SVDs inside OpenCV) gives results that depend on the 32-byte alignment of its heap
# buffers: capture/rig.yaml changed in its last digits from run to run. An RPATH
# (DT_RPATH, which unlike DT_RUNPATH also serves the libraries' own dependencies) puts Debian's
# reference libblas3 / liblapack3 first for facecap's processes only; the machine stays as it is.
option(FACECAP_REFERENCE_LAPACK "Run facecap's binaries with the reference BLAS/LAPACK" ON)
set(FACECAP_LAPACK_DIR /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/lapack)
set(FACECAP_BLAS_DIR /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/blas)
if(FACECAP_REFERENCE_LAPACK AND EXISTS ${FACECAP_LAPACK_DIR}/liblapack.so.3
   AND EXISTS ${FACECAP_BLAS_DIR}/libblas.so.3)
  add_link_options("LINKER:--disable-new-dtags"
                   "LINKER:-rpath,${FACECAP_LAPACK_DIR}:${FACECAP_BLAS_DIR}")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(TBB REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)

# The layers, lowest first (ARCHITECTURE.md; scripts/check_structure.py keeps them so): each
# folder builds one library and includes headers of its own layer and those below it only.
add_subdirectory(core)
add_subdirectory(capture)
add_subdirectory(synth)
add_subdirectory(reconstruct)
add_subdirectory(landmarks)
add_subdirectory(interpolate)
add_subdirectory(select)
add_subdirectory(export)
add_subdirectory(animate)
add_subdirectory(report)
add_subdirectory(pipeline)
add_subdirectory(app)

if(FACECAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(FACECAP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
