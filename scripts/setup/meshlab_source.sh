#!/usr/bin/env bash
# Prints the path of a MeshLab 2025.07 source tree (headers for the plugin, sources for the GUI).
# Uses $MESHLAB_SOURCE_DIR when set (e.g. a checkout of the MeshLab-2025.07 tag with vcglib);
# otherwise fetches Debian's orig tarball once into the cache and unpacks it there.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=apt_private.sh
source "$here/apt_private.sh"

if [[ -n "${MESHLAB_SOURCE_DIR:-}" ]]; then
  [[ -f "$MESHLAB_SOURCE_DIR/src/common/plugins/interfaces/filter_plugin.h" ]] || {
    echo "setup: MESHLAB_SOURCE_DIR=$MESHLAB_SOURCE_DIR has no src/common/plugins/interfaces/filter_plugin.h" >&2
    exit 1
  }
  echo "$MESHLAB_SOURCE_DIR"
  exit 0
fi

cache=${SDSTYLIZE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sdstylize}
tree="$cache/meshlab-2025.07"
tarball="meshlab_2025.07~dfsg.orig.tar.xz"
sum=d22c98d362f2a284e481af8dbfc272b2222f5b9c67b3cf8bec57d1c3161886f4

if [[ -f "$tree/.complete" ]]; then
  echo "$tree"
  exit 0
fi

mkdir -p "$cache/apt-src"
if ! sha256_ok "$cache/$tarball" "$sum"; then
  echo "setup: fetching the MeshLab 2025.07 source from Debian's archive" >&2
  apt_private_init "$cache/apt-src" sid deb-src >&2
  # apt exits non-zero when the .dsc of the revision answers 404; the orig tarball is what counts.
  (cd "$cache" && apt_private source --download-only -qq meshlab=2025.07~dfsg-4 >&2) || true
  sha256_ok "$cache/$tarball" "$sum" || {
    echo "setup: could not fetch $tarball (or its sha256 differs); set MESHLAB_SOURCE_DIR to a MeshLab 2025.07 source tree" >&2
    exit 1
  }
fi

rm -rf "$tree.tmp"
mkdir -p "$tree.tmp"
tar -xf "$cache/$tarball" -C "$tree.tmp" --strip-components=1
rm -rf "$tree"
mv "$tree.tmp" "$tree"
touch "$tree/.complete"
echo "$tree"
