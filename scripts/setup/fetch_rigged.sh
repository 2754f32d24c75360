#!/usr/bin/env bash
# Fetches real rigged glTF characters from Debian's archive into the cache and prints the folder:
# the Khronos sample models RiggedFigure and RiggedSimple (CC-BY 4.0, Cesium) that Debian's
# qt3d5-examples 5.15.8+dfsg-2 ships. Only those files are kept; the 266 MB package is deleted
# once they are extracted. Idempotent: a completed folder is reused.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=apt_private.sh
source "$here/apt_private.sh"

cache=${SDSTYLIZE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sdstylize}
out="$cache/rigged-khronos"
version=5.15.8+dfsg-2
deb="qt3d5-examples_${version}_amd64.deb"
sum=ebc1e303e638e05d4b12b5b2f237fe7709d4a502c248fc6a6d3414a0fd820d84
if [[ -f "$out/.complete" ]]; then
  echo "$out"
  exit 0
fi
mkdir -p "$cache/debs" "$out"
if ! sha256_ok "$cache/debs/$deb" "$sum"; then
  echo "setup: fetching qt3d5-examples (Khronos' rigged glTF samples, 266 MB) from Debian" >&2
  (cd "$cache/debs" && apt-get download -qq "qt3d5-examples=$version" >&2) || {
    suite=$(grep -h -E '^Suites:' /etc/apt/sources.list.d/*.sources 2>/dev/null | head -n1 | awk '{print $2}')
    apt_private_init "$cache/apt-bin" "${suite:-bookworm}" deb >&2
    (cd "$cache/debs" && apt_private download -qq "qt3d5-examples=$version" >&2)
  }
  sha256_ok "$cache/debs/$deb" "$sum" || {
    echo "setup: $deb is missing or its sha256 differs" >&2
    exit 1
  }
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
assets=./usr/lib/x86_64-linux-gnu/qt5/examples/qt3d/exampleresources/assets/gltf/2.0
dpkg-deb --fsys-tarfile "$cache/debs/$deb" | tar -x -C "$tmp" "$assets/RiggedFigure" "$assets/RiggedSimple"
cp -r "$tmp/$assets/RiggedFigure" "$tmp/$assets/RiggedSimple" "$out/"
rm -f "$cache/debs/$deb"
touch "$out/.complete"
echo "$out"
