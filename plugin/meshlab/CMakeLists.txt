# The MeshLab filter plugin: headers from a MeshLab 2025.07 source tree, linked against the
# double-precision libmeshlab-common.so that pymeshlab 2025.7.post1 ships
# (MESHLAB_SOURCE_DIR and PYMESHLAB_LIB_DIR: ../cmake/meshlab_sdk.cmake).
find_library(MESHLAB_COMMON_LIBRARY meshlab-common PATHS "${PYMESHLAB_LIB_DIR}" NO_DEFAULT_PATH REQUIRED)

find_package(Qt5 5.15 REQUIRED COMPONENTS Core Gui Widgets OpenGL Xml)
find_path(GLEW_INCLUDE_DIR GL/glew.h REQUIRED)

add_library(meshlab-common SHARED IMPORTED)
set_target_properties(meshlab-common PROPERTIES IMPORTED_LOCATION "${MESHLAB_COMMON_LIBRARY}")

add_library(filter_sd_stylization MODULE
  filter_sd_stylization.cpp
  filter_sd_stylization.h
  inspection_layers.cpp
  inspection_layers.h
  mesh_conversion.cpp
  mesh_conversion.h
  picked_points.cpp
  picked_points.h)
# No RPATH: the plugin is loaded into a process (pymeshlab, MeshLab) that already holds
# libmeshlab-common.so and its Qt.
set_target_properties(filter_sd_stylization PROPERTIES
  AUTOMOC ON
  SKIP_BUILD_RPATH ON
  LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/plugins")
# The plugin loader compares the first characters of the version and the scalar size.
target_compile_definitions(filter_sd_stylization PRIVATE
  MESHLAB_VERSION=2025.07d MESHLAB_SCALAR=double)
target_include_directories(filter_sd_stylization SYSTEM PRIVATE
  "${MESHLAB_SOURCE_DIR}/src" "${MESHLAB_SOURCE_DIR}/src/vcglib" "${GLEW_INCLUDE_DIR}")
target_link_libraries(filter_sd_stylization PRIVATE
  sdstylize_core meshlab-common Qt5::Core Qt5::Gui Qt5::Widgets Qt5::OpenGL Qt5::Xml)
target_compile_options(filter_sd_stylization PRIVATE ${SDSTYLIZE_WARNINGS})
# A scalar or version mismatch becomes a link error here instead of a load error in MeshLab.
target_link_options(filter_sd_stylization PRIVATE
  "LINKER:--no-undefined" "LINKER:-rpath-link,${PYMESHLAB_LIB_DIR}")
