#!/usr/bin/env bash
# Installs the Debian/Ubuntu packages the build and the tests need, only those missing.
# Idempotent: when everything is installed it only runs dpkg-query.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config git xz-utils
  qtbase5-dev libqt5opengl5-dev libeigen3-dev libglew-dev libgl-dev libglu1-mesa-dev
  libsuitesparse-dev libopenblas-dev nlohmann-json3-dev libgtest-dev
  clang-format python3-venv
  xvfb xdotool openbox imagemagick x11-utils libosmesa6 libxrender1
)

# node and npm run the glTF validator (scripts/setup/gltf_validator.sh): Debian's, unless the
# machine has them already (NodeSource's nodejs bundles npm, and conflicts with Debian's npm).
command -v node >/dev/null || packages+=(nodejs)
command -v npm >/dev/null || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  exit 0
fi

echo "setup: installing system packages: ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || {
    echo "setup: need root (or sudo) to install: ${missing[*]}" >&2
    exit 1
  }
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
