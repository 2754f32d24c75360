#!/usr/bin/env bash
# `make gui [MESH=file]`: the MeshLab 2025.07 GUI (scripts/setup/build_gui.sh, built once and
# cached) with the SD plugin loaded and a sample character open, by default the procedural
# humanoid. Uses the user's own MeshLab settings; needs an X display (headless: xvfb-run -a).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)

mesh=${1:-$root/build/samples/procedural/humanoid_A.ply}
[[ -f $mesh ]] || {
  echo "gui: no such mesh: $mesh" >&2
  exit 1
}
run=$(bash "$root/scripts/setup/build_gui.sh")
[[ -n ${DISPLAY:-} ]] || {
  echo "gui: no X display (DISPLAY is unset); on a headless machine run: xvfb-run -a make gui" >&2
  exit 1
}

# The filter needs the character's skeleton: next to the mesh, or in data/skeletons/.
name=$(basename "${mesh%.*}")
for skeleton in "${mesh%.*}.skeleton.json" "$root/data/skeletons/$name.skeleton.json"; do
  if [[ -f $skeleton ]]; then
    echo "gui: skeleton file for $name: $skeleton" >&2
    break
  fi
done
echo "gui: the filter is in Filters > Smoothing, Fairing and Deformation > SD Stylization" >&2
installed=${XDG_DATA_HOME:-$HOME/.local/share}/VCG/MeshLab_64bit_dp/MeshLabExtraPlugins/2025.07d
if [[ -f $installed/libfilter_sd_stylization.so ]]; then
  echo "gui: warning: another copy of the plugin is installed in $installed;" \
    "remove it to be sure MeshLab runs this build's" >&2
fi
exec "$run/meshlab" "$mesh"
