#!/usr/bin/env bash
# Helpers to fetch files from Debian's archive without touching the user's apt configuration:
# apt runs with its own source list and state under the project's cache.
# Sourced by the fetch scripts; defines apt_private_init SUITE TYPE and apt_private.

# The archive URI comes from the machine's own apt sources (no host name is written here).
apt_archive_uri() {
  local uri=""
  if compgen -G "/etc/apt/sources.list.d/*.sources" >/dev/null; then
    uri=$(grep -h -E '^URIs:' /etc/apt/sources.list.d/*.sources | grep -v -- '-security' |
      head -n1 | awk '{print $2}')
  fi
  if [[ -z "$uri" && -f /etc/apt/sources.list ]]; then
    uri=$(grep -h -E '^deb ' /etc/apt/sources.list | grep -v -- '-security' | head -n1 |
      awk '{for (i = 2; i <= NF; i++) if ($i ~ /^[a-z]+:\/\//) {print $i; exit}}')
  fi
  [[ -n "$uri" ]] || {
    echo "setup: no Debian archive URI found in /etc/apt/sources*" >&2
    return 1
  }
  echo "${uri%/}"
}

# apt_private_init DIR SUITE TYPE: writes DIR/sources.list with one entry and updates its lists.
apt_private_init() {
  local dir=$1 suite=$2 type=$3 uri
  uri=$(apt_archive_uri)
  mkdir -p "$dir/lists/partial" "$dir/parts" "$dir/archives/partial"
  echo "$type $uri $suite main" >"$dir/sources.list"
  APT_PRIVATE_OPTS=(
    -o "Dir::Etc::SourceList=$dir/sources.list"
    -o "Dir::Etc::SourceParts=$dir/parts"
    -o "Dir::State::Lists=$dir/lists"
    -o "Dir::Cache::Archives=$dir/archives"
    -o "APT::Sandbox::User=root"
  )
  apt-get "${APT_PRIVATE_OPTS[@]}" -qq update
}

apt_private() {
  apt-get "${APT_PRIVATE_OPTS[@]}" "$@"
}

# sha256_ok FILE SUM
sha256_ok() {
  [[ -f "$1" ]] && [[ "$(sha256sum "$1" | awk '{print $1}')" == "$2" ]]
}
