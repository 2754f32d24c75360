#!/usr/bin/env bash
# Fetches the corpus of real game characters (issue 9) from Debian's archive into the cache and
# prints its folder: megaglest-data 3.13.0-3 (G3D units), openarena-data 0.8.5split-14 (MD3
# players), minetest-data 5.6.1+dfsg+~1.9.0mt8+dfsg-2 (the B3D player), ufoai-data 2.5-2
# (MD2 soldiers and aliens), about 600 MB of packages kept in the cache, and 0ad-data 0.0.26-1
# (PMD animals): its 1.4 GB package is fetched once, its 3.2 GB public.zip extracted, the few
# members the animals read kept in a small zip, and both deleted. Only the members the
# characters need are extracted; sdstylize.corpus.build converts them to PLY and OBJ and writes
# manifest.json. Idempotent: a folder completed by the same converter is reused.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=apt_private.sh
source "$here/apt_private.sh"

cache=${SDSTYLIZE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sdstylize}
python=${PYTHON:-python3}
corpus() { PYTHONPATH="$here/.." "$python" -m sdstylize.corpus.build "$@"; }
# The converter's version: a changed reader, writer or table rebuilds the folder, in a folder of
# its own (worktrees with different tables share the cache without overwriting each other's).
stamp=$(cat "$here"/../sdstylize/corpus/*.py | sha256sum | awk '{print $1}')
out="$cache/corpus-${stamp:0:16}"

if [[ -f "$out/.complete" && "$(cat "$out/.complete")" == "$stamp" ]]; then
  echo "$out"
  exit 0
fi
mkdir -p "$cache/debs"
# "package version sha256 archive" lines (archive "-" for none), from the corpus's own table (scripts/sdstylize/corpus).
mapfile -t packages < <(corpus --packages)

private=""
# fetch NAME VERSION SHA256: the package's .deb into the cache, checked.
fetch() {
  local name=$1 version=$2 sum=$3 deb="$cache/debs/${1}_${2//:/%3a}_all.deb"
  sha256_ok "$deb" "$sum" && return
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
}

tmp=$(mktemp -d "$cache/.corpus-tmp-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
for entry in "${packages[@]}"; do
  read -r name version sum archive <<<"$entry"
  deb="$cache/debs/${name}_${version//:/%3a}_all.deb"
  mkdir -p "$tmp/source/$name"
  if [[ "$archive" == - ]]; then
    fetch "$name" "$version" "$sum"
    mapfile -t members < <(corpus --members "$name")
    dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$tmp/source/$name" --wildcards "${members[@]}"
    continue
  fi
  # A package with an archive too big to keep: only the members the corpus reads stay cached.
  kept="$cache/debs/${name}_${version//:/%3a}_kept.zip"
  if ! corpus --kept "$name" "$kept"; then
    fetch "$name" "$version" "$sum"
    echo "setup: extracting $archive from $name" >&2
    dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$tmp" "./$archive"
    corpus --keep "$name" "$tmp/$archive" "$tmp/kept.zip"
    mv "$tmp/kept.zip" "$kept"
    rm -f "$tmp/$archive" "$deb"
  fi
  mkdir -p "$tmp/source/$name/$(dirname "$archive")"
  ln -s "$kept" "$tmp/source/$name/$archive"
done
echo "setup: converting the corpus characters" >&2
corpus "$tmp/source" "$tmp/corpus"
rm -rf "$out"
mv "$tmp/corpus" "$out"
echo "$stamp" >"$out/.complete"
echo "$out"
