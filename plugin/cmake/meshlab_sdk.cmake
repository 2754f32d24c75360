# Where the plugin's build finds MeshLab 2025.07: its headers and pymeshlab's
# libmeshlab-common.so. Explicit values (-D or the environment) come first.
#
# Headers, first found: MESHLAB_SOURCE_DIR (a checkout of MeshLab's tag MeshLab-2025.07 with
# vcglib); the Debian source that scripts/setup/meshlab_source.sh unpacks into the project's
# cache (the set-up's build uses it too, so ccache serves both); plugin/meshlab-sdk, the header
# subset an sdist carries. Searched at every configure (not cached), as the build dir may outlive
# either.
set(MESHLAB_SOURCE_DIR "$ENV{MESHLAB_SOURCE_DIR}" CACHE PATH
  "MeshLab 2025.07 source tree (with src/common and src/vcglib); empty: searched")
if(NOT MESHLAB_SOURCE_DIR)
  if(DEFINED ENV{SDSTYLIZE_CACHE})
    set(_sdstylize_cache "$ENV{SDSTYLIZE_CACHE}")
  elseif(DEFINED ENV{XDG_CACHE_HOME})
    set(_sdstylize_cache "$ENV{XDG_CACHE_HOME}/sdstylize")
  else()
    set(_sdstylize_cache "$ENV{HOME}/.cache/sdstylize")
  endif()
  foreach(_tree "${_sdstylize_cache}/meshlab-2025.07" "${CMAKE_CURRENT_LIST_DIR}/../meshlab-sdk")
    if(EXISTS "${_tree}/src/common/plugins/interfaces/filter_plugin.h")
      get_filename_component(MESHLAB_SOURCE_DIR "${_tree}" ABSOLUTE)
      break()
    endif()
  endforeach()
endif()
if(NOT EXISTS "${MESHLAB_SOURCE_DIR}/src/common/plugins/interfaces/filter_plugin.h")
  message(FATAL_ERROR
    "No MeshLab 2025.07 headers (MESHLAB_SOURCE_DIR='${MESHLAB_SOURCE_DIR}'). Either run "
    "`bash scripts/setup/meshlab_source.sh` in the source tree (it fetches Debian's MeshLab "
    "2025.07 source into ${_sdstylize_cache}, without root), or set MESHLAB_SOURCE_DIR to a "
    "checkout of MeshLab's tag MeshLab-2025.07 with its vcglib submodule, or build from the "
    "sdist (it carries the headers).")
endif()
message(STATUS "MeshLab 2025.07 headers: ${MESHLAB_SOURCE_DIR}")

# pymeshlab's runtime: asked of the Python that builds (scikit-build-core's build environment
# holds pymeshlab, build.requires in pyproject.toml), without importing it. Asked again when the
# one found before is gone (pip deletes its build environment after each build).
set(PYMESHLAB_LIB_DIR "" CACHE PATH "Folder holding pymeshlab's libmeshlab-common.so")
if(NOT EXISTS "${PYMESHLAB_LIB_DIR}/libmeshlab-common.so")
  unset(MESHLAB_COMMON_LIBRARY CACHE)
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import importlib.util, os; s = importlib.util.find_spec('pymeshlab'); print(os.path.join(s.submodule_search_locations[0], 'lib') if s else '')"
    OUTPUT_VARIABLE _pymeshlab_lib OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT EXISTS "${_pymeshlab_lib}/libmeshlab-common.so")
    message(FATAL_ERROR
      "pymeshlab 2025.7.post1 is not installed for ${Python3_EXECUTABLE}: "
      "pip install pymeshlab==2025.7.post1, or set PYMESHLAB_LIB_DIR to its lib folder.")
  endif()
  set(PYMESHLAB_LIB_DIR "${_pymeshlab_lib}" CACHE PATH
    "Folder holding pymeshlab's libmeshlab-common.so" FORCE)
endif()
