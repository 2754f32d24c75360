#!/usr/bin/env bash
# Builds the MeshLab 2025.07 GUI from the cached MeshLab source tree against pymeshlab's
# double-precision runtime (scripts/gui/CMakeLists.txt), and assembles the run folder build/gui:
#   meshlab, the test probe, Qt's xcb plugins   (copies from the cached build)
#   lib -> pymeshlab's lib/                     (libmeshlab-common(-gui).so, Qt 5.15.2)
#   plugins/                                    (the GUI-only plugins built here, links to
#                                                pymeshlab's stock plugins and the SD plugin)
# The build is cached in $SDSTYLIZE_CACHE/meshlab-gui/<key>, the key hashing the source tree,
# these build scripts, pymeshlab's runtime and the toolchain: a no-op when nothing changed.
# Prints the run folder. Exit status 3: the GUI cannot be built on this machine.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
cache=${SDSTYLIZE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sdstylize}
PY=$root/.venv/bin/python

say() { echo "build_gui: $*" >&2; }

# pymeshlab's bundled runtime is a Linux x86_64 wheel; elsewhere there is nothing to build on.
if [[ "$(uname -sm)" != "Linux x86_64" ]]; then
  say "the GUI build needs Linux x86_64 (pymeshlab's bundled runtime), not $(uname -sm)"
  exit 3
fi
[[ -x $PY ]] || {
  say "no .venv: run make setup first"
  exit 1
}
meshlab=$(bash scripts/setup/meshlab_source.sh)
pymeshlab_lib=$("$PY" -c 'import os, pymeshlab; print(os.path.join(os.path.dirname(pymeshlab.__file__), "lib"))')
if [[ ! -f $pymeshlab_lib/libmeshlab-common-gui.so ]]; then
  say "pymeshlab at $pymeshlab_lib ships no libmeshlab-common-gui.so"
  exit 3
fi
plugin=$root/build/plugin/plugins/libfilter_sd_stylization.so
[[ -f $plugin ]] || {
  say "no $plugin: run make setup first"
  exit 1
}

# Relative names and file contents only, so every clone of the repo shares one build.
key=$(
  {
    (cd "$meshlab" && find src/meshlab src/common src/common_gui src/vcglib src/cmake -type f \
      -print0 | sort -z | xargs -0 sha256sum)
    cat scripts/setup/build_gui.sh scripts/gui/CMakeLists.txt scripts/gui/probe/*.cpp
    (cd "$pymeshlab_lib" && sha256sum libmeshlab-common.so libmeshlab-common-gui.so \
      libexternal-glew.so libQt5*.so.5)
    dpkg-query -W qtbase5-dev libglew-dev libeigen3-dev
    c++ --version | head -n1
  } | sha256sum | cut -c1-16
)
gui_cache=$cache/meshlab-gui
prefix=$gui_cache/$key
mkdir -p "$gui_cache"

# One build (and run folder update) at a time, even from two clones or test sessions.
exec 9>"$gui_cache/.lock"
flock 9
if [[ ! -f $prefix/.complete ]]; then
  say "building the MeshLab 2025.07 GUI (a few minutes, once; cached in $prefix)"
  # One build tree for every key: a new key (an edited script, another pymeshlab) rebuilds
  # only what changed.
  work=$gui_cache/build
  log=$gui_cache/build.log
  launcher=()
  if command -v ccache >/dev/null; then
    export CCACHE_DIR=${CCACHE_DIR:-$cache/ccache}
    launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  fi
  started=$SECONDS
  if ! {
    cmake -S scripts/gui -B "$work" -G Ninja "${launcher[@]}" \
      -DMESHLAB_SOURCE_DIR="$meshlab" -DPYMESHLAB_LIB_DIR="$pymeshlab_lib" \
      -DCMAKE_INSTALL_PREFIX="$prefix.tmp" &&
      ninja -C "$work" &&
      rm -rf "$prefix.tmp" &&
      cmake --install "$work"
  } >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    say "the GUI build failed; full log: $log"
    exit 1
  fi
  rm -rf "$prefix"
  mv "$prefix.tmp" "$prefix"
  touch "$prefix/.complete"
  say "built in $((SECONDS - started)) s"
  # Keep the two newest builds (another clone may use the other one) and the build tree.
  find "$gui_cache" -mindepth 1 -maxdepth 1 -type d -not -name build -printf '%T@ %p\n' |
    sort -rn | tail -n +3 | cut -d' ' -f2- | xargs -r rm -rf
fi

# The run folder. The executable is copied, not linked: Qt and MeshLab find lib/, plugins/ and
# Qt's plugins next to the real path of the executable. Left alone when it is up to date, so a
# MeshLab running from it (another test session) keeps its files.
run=$root/build/gui
stamp=$(printf '%s\n' "$key" "$pymeshlab_lib" "$plugin" "$pymeshlab_lib"/plugins/*.so)
if [[ ! -f $run/stamp || "$(cat "$run/stamp")" != "$stamp" ]]; then
  rm -rf "$run.tmp"
  mkdir -p "$run.tmp/plugins"
  cp -a "$prefix/bin/." "$run.tmp/"
  ln -s "$pymeshlab_lib" "$run.tmp/lib"
  ln -s "$pymeshlab_lib"/plugins/*.so "$run.tmp/plugins/"
  ln -s "$plugin" "$run.tmp/plugins/"
  echo "$stamp" >"$run.tmp/stamp"
  rm -rf "$run"
  mv "$run.tmp" "$run"
fi
echo "$run"
