#!/usr/bin/env bash
# The whole set-up, idempotent and quick when nothing changed:
#   system packages -> .venv (pinned) -> MeshLab 2025.07 sources -> plugin build -> sample meshes.
# Everything downloaded is cached in ${SDSTYLIZE_CACHE:-~/.cache/sdstylize}; builds go to build/.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
export SDSTYLIZE_CACHE=${SDSTYLIZE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sdstylize}
mkdir -p "$SDSTYLIZE_CACHE" build

step() { echo "setup: $*" >&2; }

bash scripts/setup/system_packages.sh

# Python environment, reinstalled only when the pins or the package metadata change.
python=${PYTHON:-python3}
stamp=.venv/.sdstylize-setup
want=$(cat scripts/setup/requirements.txt pyproject.toml | sha256sum | awk '{print $1}')
if [[ ! -x .venv/bin/python || ! -f $stamp || "$(cat "$stamp")" != "$want" ]]; then
  step "creating .venv with the pinned Python dependencies"
  [[ -x .venv/bin/python ]] || "$python" -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -r scripts/setup/requirements.txt
  # Editable: no CMake here (pyproject.toml), the package loads build/plugin/plugins below.
  .venv/bin/python -m pip install -q --no-deps --no-build-isolation -e .
  echo "$want" >"$stamp"
fi
PY=$root/.venv/bin/python

meshlab=$(bash scripts/setup/meshlab_source.sh)
pymeshlab_lib=$("$PY" -c 'import os, pymeshlab; print(os.path.join(os.path.dirname(pymeshlab.__file__), "lib"))')

# The plugin and the core tests (ccache keeps rebuilds of a clean clone short).
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_DIR=${CCACHE_DIR:-$SDSTYLIZE_CACHE/ccache}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
if [[ ! -f build/plugin/build.ninja ]]; then
  step "configuring the plugin build"
  cmake -S plugin -B build/plugin -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" \
    -DMESHLAB_SOURCE_DIR="$meshlab" -DPYMESHLAB_LIB_DIR="$pymeshlab_lib" >/dev/null
fi
ninja -C build/plugin >/dev/null || ninja -C build/plugin

# Sample characters: CGAL's and anny's from the registries, and the procedural ones.
samples=$(PYTHON="$PY" bash scripts/setup/fetch_samples.sh)
mkdir -p build/samples
ln -sfn "$samples/cgal" build/samples/cgal
ln -sfn "$samples/anny" build/samples/anny
# Real game characters (issue 9), from Debian's game data packages.
ln -sfn "$(PYTHON="$PY" bash scripts/setup/fetch_corpus.sh)" build/samples/corpus
want=$(sha256sum scripts/sdstylize/procedural.py | awk '{print $1}')
if [[ ! -f build/samples/procedural/.stamp || "$(cat build/samples/procedural/.stamp)" != "$want" ]]; then
  step "generating the procedural characters"
  "$PY" -m sdstylize.procedural build/samples/procedural >/dev/null
  echo "$want" >build/samples/procedural/.stamp
fi

# The glTF validator the rig tests run on every glTF they write (issue 11).
ln -sfn "$(bash scripts/setup/gltf_validator.sh)" build/gltf-validator
# Real rigged glTF characters (the Khronos samples Debian ships), for the rig tests.
ln -sfn "$(bash scripts/setup/fetch_rigged.sh)" build/samples/khronos
