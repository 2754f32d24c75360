# The MeshLab 2025.07 GUI (src/meshlab, with MeshLab's own CMakeLists) built against the runtime
# that pymeshlab 2025.7.post1 ships: its double-precision libmeshlab-common(-gui).so and its
# Qt 5.15.2. The GUI then loads pymeshlab's stock plugins and the SD plugin unchanged, and runs the
# very code the pymeshlab path runs. Also builds the GUI-only plugins pymeshlab lacks and the
# test probe (see probe/gui_probe.cpp).
cmake_minimum_required(VERSION 3.18)
project(sdstylize_meshlab_gui LANGUAGES C CXX)

set(MESHLAB_SOURCE_DIR "" CACHE PATH "MeshLab 2025.07 source tree")
set(PYMESHLAB_LIB_DIR "" CACHE PATH "pymeshlab's lib folder (libmeshlab-common.so, Qt 5.15.2)")
if(NOT EXISTS "${MESHLAB_SOURCE_DIR}/src/meshlab/CMakeLists.txt")
  message(FATAL_ERROR "MESHLAB_SOURCE_DIR=${MESHLAB_SOURCE_DIR} has no src/meshlab")
endif()
if(NOT EXISTS "${PYMESHLAB_LIB_DIR}/libmeshlab-common-gui.so")
  message(FATAL_ERROR "PYMESHLAB_LIB_DIR=${PYMESHLAB_LIB_DIR} has no libmeshlab-common-gui.so")
endif()

# MeshLab's global settings (C++14 floor, automoc/uic/rcc), then C++17 like the plugin.
include("${MESHLAB_SOURCE_DIR}/src/cmake/meshlab_global_settings.cmake")
include("${MESHLAB_SOURCE_DIR}/src/cmake/meshlab_tools.cmake")
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_BUILD_TYPE Release)
# No absolute paths into the venv in what gets cached: RPATHs are set per target below.
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH OFF)
set(CMAKE_BUILD_WITH_INSTALL_RPATH ON)

find_package(OpenGL REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_path(GLEW_INCLUDE_DIR GL/glew.h REQUIRED)
# The system Qt gives headers, moc, uic and rcc; every Qt library is then re-pointed at
# pymeshlab's copy, because libmeshlab-common.so needs symbols only that Qt build exports.
find_package(Qt5 5.15 REQUIRED COMPONENTS Core Gui Widgets OpenGL Xml Network)
foreach(component Core Gui Widgets OpenGL Xml Network)
  set(lib "${PYMESHLAB_LIB_DIR}/libQt5${component}.so.5")
  if(NOT EXISTS "${lib}")
    message(FATAL_ERROR "pymeshlab has no ${lib}")
  endif()
  get_target_property(configs Qt5::${component} IMPORTED_CONFIGURATIONS)
  set_target_properties(Qt5::${component} PROPERTIES IMPORTED_LOCATION "${lib}")
  foreach(config ${configs})
    set_target_properties(Qt5::${component} PROPERTIES IMPORTED_LOCATION_${config} "${lib}")
  endforeach()
endforeach()

function(pymeshlab_library target file)
  add_library(${target} SHARED IMPORTED)
  set_target_properties(${target} PROPERTIES IMPORTED_LOCATION "${PYMESHLAB_LIB_DIR}/${file}")
endfunction()
pymeshlab_library(external-glew libexternal-glew.so)
set_target_properties(external-glew PROPERTIES
  INTERFACE_INCLUDE_DIRECTORIES "${GLEW_INCLUDE_DIR}"
  INTERFACE_LINK_LIBRARIES OpenGL::GL)
# What MeshLab's own meshlab-common target exports (src/common/CMakeLists.txt), for the
# double-precision 2025.07d build pymeshlab ships.
pymeshlab_library(meshlab-common libmeshlab-common.so)
set_target_properties(meshlab-common PROPERTIES
  INTERFACE_COMPILE_DEFINITIONS "MESHLAB_VERSION=2025.07d;MESHLAB_SCALAR=double"
  INTERFACE_INCLUDE_DIRECTORIES
    "${MESHLAB_SOURCE_DIR}/src;${MESHLAB_SOURCE_DIR}/src/vcglib"
  INTERFACE_LINK_LIBRARIES
    "Qt5::Core;Qt5::OpenGL;Qt5::Widgets;Qt5::Xml;Qt5::Network;Eigen3::Eigen;external-glew")
pymeshlab_library(meshlab-common-gui libmeshlab-common-gui.so)
set_target_properties(meshlab-common-gui PROPERTIES INTERFACE_LINK_LIBRARIES meshlab-common)

# The variables src/meshlab/CMakeLists.txt expects from MeshLab's top-level CMakeLists.
set(VCGDIR "${MESHLAB_SOURCE_DIR}/src/vcglib")
set(MESHLAB_BIN_INSTALL_DIR bin)
set(MESHLAB_RESOURCES_DIR "${MESHLAB_SOURCE_DIR}/resources")
add_subdirectory("${MESHLAB_SOURCE_DIR}/src/meshlab" meshlab)
# The run folder (scripts/setup/build_gui.sh) puts pymeshlab's lib/ next to the executable.
# DT_RPATH rather than DT_RUNPATH: it also serves the libraries Qt dlopens (the xcb platform
# plugin needs libQt5XcbQpa.so.5, which must be pymeshlab's, matching its libQt5Gui).
set_target_properties(meshlab PROPERTIES INSTALL_RPATH "\$ORIGIN/lib")
target_link_options(meshlab PRIVATE "LINKER:--disable-new-dtags")

# The GUI-only plugins, which pymeshlab does not ship: interactive selection (edit_select, to
# mark a character's signature faces), painting (edit_paint: selection and colour brushes) and
# the standard decorations (decorate_base). MeshLab loads them from the run folder's plugins/.
set(MESHLAB_PLUGIN_OUTPUT_DIR "${CMAKE_BINARY_DIR}/plugins")
set(MESHLAB_PLUGIN_INSTALL_DIR bin/plugins)
foreach(plugin edit_select edit_paint decorate_base)
  add_subdirectory("${MESHLAB_SOURCE_DIR}/src/meshlabplugins/${plugin}" plugins/${plugin})
endforeach()

add_library(sdstylize_gui_probe SHARED probe/gui_probe.cpp)
set_target_properties(sdstylize_gui_probe PROPERTIES
  AUTOMOC ON INSTALL_RPATH "\$ORIGIN/lib")
target_link_libraries(sdstylize_gui_probe PRIVATE Qt5::Core Qt5::Gui Qt5::Widgets Qt5::Network)
target_compile_options(sdstylize_gui_probe PRIVATE -Wall -Wextra)
target_link_options(sdstylize_gui_probe PRIVATE "LINKER:--disable-new-dtags")
install(TARGETS sdstylize_gui_probe LIBRARY DESTINATION bin)
# Qt looks for its plugins next to the executable too: the system's xcb platform plugin and its
# GLX integration (pymeshlab ships none; Qt accepts a 5.15.8 plugin in a 5.15.2 runtime).
install(FILES $<TARGET_FILE:Qt5::QXcbIntegrationPlugin> DESTINATION bin/platforms)
install(FILES $<TARGET_FILE:Qt5::QXcbGlxIntegrationPlugin> DESTINATION bin/xcbglintegrations)
