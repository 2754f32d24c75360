#!/usr/bin/env bash
# Installs the Khronos glTF validator (npm gltf-validator, run under node by the rig tests) into
# the cache and prints its folder. Idempotent: an installed version is reused.
set -euo pipefail
cache=${SDSTYLIZE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sdstylize}
version=2.0.0-dev.3.10
out="$cache/gltf-validator-$version"
if [[ ! -f "$out/node_modules/gltf-validator/package.json" ]]; then
  echo "setup: installing gltf-validator $version from npm" >&2
  mkdir -p "$out"
  npm install --silent --no-audit --no-fund --prefix "$out" "gltf-validator@$version" >&2
fi
echo "$out/node_modules/gltf-validator"
