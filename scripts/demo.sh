#!/usr/bin/env bash
# The main job on the bundled default, from a fresh clone: installs what is missing, builds, then
#   speech (assets/speech/jfk.flac) -> gesture BVH with the bundled demo model -> a plot of labels and
#   wrists -> the gestures baked onto the GENEA avatar in Blender (headless) -> a Workbench MP4 with the
#   sound and a still. Everything lands in out/demo/. Where ../shared/data holds the ZEGGS takes (or
#   COVERBAL_SHARED_DATA names them), the first 8 s of take 003's speech are rendered too, the generated motion beside
#   the real take of the same speech (out/demo/beside_real/: take 003 is one the demo model was trained on).
#   scripts/demo.sh [--no-render]      (--no-render: stop after the BVH and the plot)
# SPDX-License-Identifier: GPL-3.0-or-later
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
render=1
[[ "${1:-}" == "--no-render" ]] && render=0
"$root/scripts/setup.sh" "$root/build"
out="$root/out/demo"
mkdir -p "$out"
export COVERBAL_MODULE_DIR="$root/build/native"
model="$root/addon/coverbal/models/demo.cvb"
clip="$root/assets/speech/jfk.flac"
coverbal="$root/build/native/coverbal"

"$coverbal" info "$model" | head -7
"$coverbal" generate "$model" "$clip" -o "$out/jfk_gestures.bvh" --fps 30 --labels-out "$out/jfk_labels.csv"
/usr/bin/python3 "$root/scripts/plot_generated.py" "$model" "$clip" "$out/jfk_gestures.png"
if ((render)); then
  echo "demo: baking onto the GENEA avatar and rendering the preview (a few minutes on 2 cores)"
  blender --background --factory-startup --python-exit-code 1 --python "$root/scripts/render_preview.py" -- \
    --speech "$clip" --rig "$root/assets/rigs/genea_avatar.fbx" --out-dir "$out" --fps 24 \
    > "$out/render.log" 2>&1 || { tail -30 "$out/render.log"; exit 1; }
  grep "render_preview:" "$out/render.log"
  zeggs="${COVERBAL_SHARED_DATA:-$root/../shared/data}/zeggs"
  take="$zeggs/003_Neutral_2"
  if [[ -f "$take.wav" && -f "$take.bvh" ]]; then
    echo "demo: the same beside the real take of ZEGGS 003 (8 s; a few more minutes)"
    blender --background --factory-startup --python-exit-code 1 --python "$root/scripts/render_preview.py" -- \
      --speech "$take.wav" --beside "$take.bvh" --rig "$root/assets/rigs/genea_avatar.fbx" \
      --out-dir "$out/beside_real" --fps 24 --seconds 8 --resolution 800 400 \
      > "$out/beside_real.log" 2>&1 || { tail -30 "$out/beside_real.log"; exit 1; }
    grep "render_preview:" "$out/beside_real.log"
  else
    echo "demo: no ZEGGS take in $zeggs: no preview beside a real take"
  fi
fi
echo "demo: results in $out: jfk_gestures.bvh (30 fps), jfk_labels.csv, jfk_gestures.png" \
  "$( ((render)) && echo ', preview.mp4 (with sound), preview.png, preview.blend')" \
  "$( ((render)) && [[ -d "$out/beside_real" ]] && echo ', beside_real/preview.mp4 (generated | real take)')"
