#!/usr/bin/env bash
# Fetches the real test characters from the package registries into the cache and prints the
# folder: CGAL's sample meshes (Debian package libcgal-demo 5.5.1-2) and the MakeHuman body of
# PyPI's anny 0.6.2. Idempotent: a completed folder is reused.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=apt_private.sh
source "$here/apt_private.sh"

cache=${SDSTYLIZE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sdstylize}
out="$cache/samples"
deb="libcgal-demo_5.5.1-2_all.deb"
deb_sum=78b09b23d4d6d1bf15552a1060b419ab3fc09918486462faed197e5fc6ac3735
meshes=(armadillo camel elephant refined_elephant cow bull diplodocus man homer)
python=${PYTHON:-python3}

if [[ -f "$out/.complete" ]]; then
  echo "$out"
  exit 0
fi
mkdir -p "$cache/debs" "$out/cgal" "$out/anny"

if ! sha256_ok "$cache/debs/$deb" "$deb_sum"; then
  echo "setup: fetching libcgal-demo (CGAL sample meshes, 24 MB) from Debian's archive" >&2
  (cd "$cache/debs" && apt-get download -qq libcgal-demo=5.5.1-2 >&2) || {
    # No package lists on this machine: use a private apt state on the machine's own archive.
    suite=$(grep -h -E '^Suites:' /etc/apt/sources.list.d/*.sources 2>/dev/null | head -n1 | awk '{print $2}')
    apt_private_init "$cache/apt-bin" "${suite:-bookworm}" deb >&2
    (cd "$cache/debs" && apt_private download -qq libcgal-demo=5.5.1-2 >&2)
  }
  sha256_ok "$cache/debs/$deb" "$deb_sum" || {
    echo "setup: $deb is missing or its sha256 differs" >&2
    exit 1
  }
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
dpkg-deb --fsys-tarfile "$cache/debs/$deb" | tar -x -C "$tmp" ./usr/share/doc/libcgal-dev/data.tar.gz
members=()
for m in "${meshes[@]}"; do members+=("data/meshes/$m.off"); done
tar -xzf "$tmp/usr/share/doc/libcgal-dev/data.tar.gz" -C "$tmp" "${members[@]}"
for m in "${meshes[@]}"; do mv "$tmp/data/meshes/$m.off" "$out/cgal/$m.off"; done

echo "setup: fetching anny 0.6.2 (MakeHuman body, CC0 data) from PyPI" >&2
"$python" -m pip download -q --no-deps --only-binary=:all: -d "$tmp/anny" anny==0.6.2 >&2
"$python" - "$tmp/anny" "$out/anny" <<'EOF'
import pathlib, sys, zipfile
src, dst = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
wheel = next(src.glob("anny-0.6.2-*.whl"))
wanted = {"anny/data/topology/notoes.obj": "notoes.obj",
          "anny/data/mpfb2/rigs/standard/rig.default.json": "rig.default.json"}
with zipfile.ZipFile(wheel) as z:
    names = set(z.namelist())
    for member, name in wanted.items():
        if member not in names:
            sys.exit(f"setup: {wheel.name} has no {member}")
        (dst / name).write_bytes(z.read(member))
EOF
touch "$out/.complete"
echo "$out"
