cmake_minimum_required(VERSION 3.18)
project(sdstylize VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SDSTYLIZE_MESHLAB_PLUGIN "Build the MeshLab filter plugin (needs MeshLab sources and pymeshlab)" ON)
option(SDSTYLIZE_TESTS "Build the core unit tests" ON)
# `make test-sanitize`: everything of ours (core, plugin, tests) with AddressSanitizer and
# UndefinedBehaviorSanitizer. The plugin then needs the sanitizer runtimes preloaded into its
# host process (scripts/sanitize/run.sh). Any undefined behaviour aborts, like a memory error.
option(SDSTYLIZE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(SDSTYLIZE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# SuiteSparse/CHOLMOD (Debian: libsuitesparse-dev) has no CMake config in 5.x.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
add_library(SuiteSparse::CHOLMOD UNKNOWN IMPORTED)
set_target_properties(SuiteSparse::CHOLMOD PROPERTIES
  IMPORTED_LOCATION "${CHOLMOD_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${CHOLMOD_INCLUDE_DIR}")

set(SDSTYLIZE_WARNINGS -Wall -Wextra)

add_subdirectory(core)
add_subdirectory(tools)
if(SDSTYLIZE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SDSTYLIZE_MESHLAB_PLUGIN)
  include(cmake/meshlab_sdk.cmake)
  add_subdirectory(meshlab)
endif()

# The Python wheel (pyproject.toml, scikit-build-core): the plugin goes into the sdstylize
# package and finds libmeshlab-common.so and Qt in the pymeshlab installed beside it
# (site-packages/pymeshlab/lib), whatever the path of the build machine.
if(SKBUILD AND SDSTYLIZE_MESHLAB_PLUGIN)
  set_target_properties(filter_sd_stylization PROPERTIES
    SKIP_BUILD_RPATH OFF
    BUILD_WITH_INSTALL_RPATH ON
    INSTALL_RPATH "$ORIGIN/../../pymeshlab/lib")
  install(TARGETS filter_sd_stylization LIBRARY DESTINATION sdstylize/plugins)
endif()
