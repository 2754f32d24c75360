#!/usr/bin/env bash
# Fetches the corpus of real game characters (issue 9) from Debian's archive into the cache and
# prints its folder: megaglest-data 3.13.0-3 (G3D units), openarena-data 0.8.5split-14 (MD3
# players), minetest-data 5.6.1+dfsg+~1.9.0mt8+dfsg-2 (the B3D player) and ufoai-data 2.5-2
# (MD2 soldiers and aliens), about 600 MB of packages. Only the members the characters need are
# extracted; sdstylize.corpus.build converts them to PLY and OBJ and writes manifest.json.
# Idempotent: a folder completed by the same converter is reused.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=apt_private.sh
source "$here/apt_private.sh"

cache=${SDSTYLIZE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sdstylize}
out="$cache/corpus"
python=${PYTHON:-python3}
corpus() { PYTHONPATH="$here/.." "$python" -m sdstylize.corpus.build "$@"; }
# The converter's version: a changed reader or writer rebuilds the folder.
stamp=$(cat "$here"/../sdstylize/corpus/*.py | sha256sum | awk '{print $1}')

if [[ -f "$out/.complete" && "$(cat "$out/.complete")" == "$stamp" ]]; then
  echo "$out"
  exit 0
fi
mkdir -p "$cache/debs"
# "package version sha256" lines, from the corpus's own table (scripts/sdstylize/corpus).
mapfile -t packages < <(corpus --packages)

private=""
for entry in "${packages[@]}"; do
  read -r name version sum <<<"$entry"
  deb="$cache/debs/${name}_${version//:/%3a}_all.deb"
  sha256_ok "$deb" "$sum" && continue
  echo "setup: fetching $name $version from Debian's archive" >&2
  (cd "$cache/debs" && apt-get download -qq "$name=$version" >&2) || {
    # No package lists on this machine: use a private apt state on the machine's own archive.
    if [[ -z "$private" ]]; then
      suite=$(grep -h -E '^Suites:' /etc/apt/sources.list.d/*.sources 2>/dev/null | head -n1 | awk '{print $2}')
      apt_private_init "$cache/apt-bin" "${suite:-bookworm}" deb >&2
      private=1
    fi
    (cd "$cache/debs" && apt_private download -qq "$name=$version" >&2)
  }
  sha256_ok "$deb" "$sum" || {
    echo "setup: $deb is missing or its sha256 differs from $sum" >&2
    exit 1
  }
done

tmp=$(mktemp -d "$cache/.corpus-tmp-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
for entry in "${packages[@]}"; do
  read -r name version _ <<<"$entry"
  mapfile -t members < <(corpus --members "$name")
  mkdir -p "$tmp/source/$name"
  dpkg-deb --fsys-tarfile "$cache/debs/${name}_${version//:/%3a}_all.deb" |
    tar -x -C "$tmp/source/$name" --wildcards "${members[@]}"
done
echo "setup: converting the corpus characters" >&2
corpus "$tmp/source" "$tmp/corpus"
rm -rf "$out"
mv "$tmp/corpus" "$out"
echo "$stamp" >"$out/.complete"
echo "$out"
