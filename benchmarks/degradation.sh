#!/bin/bash
# The degradation benchmark: how reconstruction, tracking and the inner eye corners
# hold up as the footage moves away from facecap's speckled, soft-lit default, one condition at a
# time and combined. For each condition it renders a session with `facecap synth` (the same face,
# rig and performance; only the named condition changes), runs capture, reconstruct and
# landmarks, measures against the ground truth with `facecap evaluate reconstruct`, and prints
# one table:
#   geometry   RMS of the reference mesh to the true surface, mm (all / measured vertices)
#   filled     the share of the reference mesh's area that is filling, not measurement
#   coverage   the seen true face within 1 mm of the reference mesh
#   drift      RMS at the last tracked frame, mm
#   endo       the error of the inner-eye-corner distance (the scale), mm
# and a picture of each condition's reference mesh coloured by its error
# (OUT/<condition>/evaluation/reconstruct/geometry_error.png).
#
#   benchmarks/degradation.sh [--out DIR] [--only NAME,...] [--large]
#
# --large adds 2048x1536 (several minutes more). The performance: jaw drop, a lip-corner pull
# and the inner brows raised, peaking at frame 15 of 30 and back (peak 40-60 mm/s); the rows
# named rom are the 16-pose range of motion at the default session's pace and at twice it
# (peak speeds in the last column, from synth.json).
# Needs the built facecap (build/facecap) and the set-up of scripts/setup.sh.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
facecap=${FACECAP:-$here/build/facecap}
out=/tmp/facecap-degradation
only=""
large=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --large) large=1; shift ;;
    -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
    *) echo "degradation.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -x "$facecap" ] || { echo "degradation.sh: no $facecap: build first (scripts/setup.sh)" >&2; exit 1; }
# The output folder is this script's: new, empty, or holding its marker (it replaces its own
# sessions there, nothing else).
marker="$out/.facecap-degradation"
if [ -e "$out" ] && [ ! -f "$marker" ] && [ -n "$(ls -A "$out" 2>/dev/null)" ]; then
  echo "degradation.sh: $out exists and is not this benchmark's output: give a new or empty --out" >&2
  exit 1
fi
mkdir -p "$out"
touch "$marker"

# config NAME KEY=VALUE...: writes OUT/NAME.yaml, the synth config of one condition. Keys:
# skin (speckle|natural), size (WxH), noise, codec, shutter, exposure, wb, light (studio|key),
# rom (0 = the gentle 30-frame performance; else the 16-pose range of motion in this many
# frames: 160 is the default session's pace, 80 twice it).
config() {
  local name=$1; shift
  local skin=speckle size=640x480 noise=1 codec=ffv1 shutter=0 exposure=0.25 wb=0 light=studio
  local rom=0
  for kv in "$@"; do eval "${kv%%=*}=\"${kv#*=}\""; done
  local w=${size%x*} h=${size#*x}
  {
    echo "seed: 1"
    echo "face: {vertices: 50000}"
    echo "performance:"
    echo "  heldout_frames: 0"
    if [ "$rom" != 0 ]; then
      echo "  frames: $rom"
      echo "  builtin: range_of_motion"
    else
      echo "  frames: 30"
      echo "  builtin: none"
      echo "  keyframes:"
      for field in jaw_drop:0.5 lip_corner_puller_left:0.6 inner_brow_raiser_left:0.6 \
                   inner_brow_raiser_right:0.6; do
        echo "    - {frame: 0, field: ${field%%:*}, weight: 0}"
        echo "    - {frame: 15, field: ${field%%:*}, weight: ${field#*:}}"
        echo "    - {frame: 29, field: ${field%%:*}, weight: 0}"
      done
    fi
    echo "rig: {width: $w, height: $h}"
    echo "calibration: {frames: 0}"
    echo "appearance:"
    echo "  noise_sigma: $noise"
    echo "  exposure_stops: $exposure"
    echo "  white_balance_stops: $wb"
    if [ "$skin" = natural ]; then
      echo "  texture_size: 4096"
      echo "  speckle_coverage: 0"
      echo "  pore_diameter_mm: 0.12"
      echo "  pores_per_mm2: 0.8"
      echo "  pore_darkness: 0.25"
      echo "  mottle: 0.06"
      echo "  stubble_per_mm2: 0.3"
      echo "  subsurface_mm: 0.25"
      echo "  subsurface_mix: 0.5"
    fi
    echo "render:"
    echo "  lighting: $light"
    if [ "$light" = key ]; then
      echo "  shadows: true"
      echo "  specular: 0.05"
    fi
    echo "  shutter: $shutter"
    echo "video: {codec: $codec}"
  } > "$out/$name.yaml"
}

natural="skin=natural"
combined="skin=natural noise=2 codec=mjpg shutter=0.5 exposure=0.35 wb=0.15 light=key"
conditions=(
  "speckle|"
  "speckle-rom1x|rom=160"
  "speckle-rom2x|rom=80"
  "natural|$natural"
  "natural+noise4|$natural noise=4"
  "natural+mjpg|$natural codec=mjpg"
  "natural+h264|$natural codec=h264"
  "natural+blur|$natural shutter=0.5"
  "natural+exposure|$natural exposure=0.5 wb=0.25"
  "natural+keylight|$natural light=key"
  "combined|$combined"
  "combined-rom2x|$combined rom=80"
  "combined-1280|$combined size=1280x1024"
)
[ "$large" = 1 ] && conditions+=("combined-2048|$combined size=2048x1536")

figure() {  # figure FILE REGEX FIELD: the FIELD-th word of the first line matching REGEX
  grep -m1 -E "$2" "$1" | awk -v f="$3" '{ gsub(",", ""); print $f }'
}

rows=()
for entry in "${conditions[@]}"; do
  name=${entry%%|*}
  if [ -n "$only" ] && [[ ",$only," != *",$name,"* ]]; then continue; fi
  # shellcheck disable=SC2086
  config "$name" ${entry#*|}
  session=$out/$name
  log=$out/$name.log
  # Only a session this script made (synth refuses an existing folder).
  if [ -e "$session" ]; then
    [ -f "$session/synth.json" ] || { echo "degradation.sh: $session is not a synth session" >&2; exit 1; }
    rm -rf "$session"
  fi
  echo "== $name" >&2
  start=$(date +%s)
  status=ok
  {
    "$facecap" synth --out "$session" --config "$out/$name.yaml" -q &&
      "$facecap" capture "$session" -q &&
      "$facecap" reconstruct "$session" &&
      "$facecap" evaluate reconstruct "$session"
  } > "$log" 2>&1 || status=failed
  endo="-"
  if [ "$status" = ok ]; then
    if "$facecap" landmarks "$session" -q >> "$log" 2>&1; then
      endo=$(/usr/bin/env python3 - "$session" <<'EOF' 2>>"$log" || echo "-"
import json, math, sys
s = sys.argv[1]
def inner(path):
    p = {l["name"]: l["position"] for l in json.load(open(path))["landmarks"]}
    return math.dist(p["endocanthion_left"], p["endocanthion_right"])
print("%.2f" % abs(inner(s + "/landmarks/landmarks.json") - inner(s + "/ground_truth/landmarks.json")))
EOF
)
    else
      endo="failed"
    fi
  fi
  seconds=$(( $(date +%s) - start ))
  peak=$(grep -o '"peak_speed_mm_per_s": [0-9.]*' "$session/synth.json" 2>/dev/null |
         awk '{ printf "%.0f", $2 }')
  if [ "$status" = ok ]; then
    rms=$(figure "$log" '^geometry +reference RMS' 4)
    measured=$(figure "$log" '^measured/filled' 6)
    [ -z "$measured" ] && measured=$rms
    coverage=$(figure "$log" '^coverage' 2)
    drift=$(figure "$log" '^drift' 5)
    filled=$(grep -m1 -E '^reference mesh' "$log" | sed -E 's/.*filled, ([0-9.]+) %.*/\1/')
    rows+=("$(printf '%-18s %9s %9s %8s %9s %8s %8s %6s %6s' "$name" "$rms" "$measured" \
      "$filled" "$coverage" "$drift" "$endo" "${peak:--}" "$seconds")")
  else
    rows+=("$(printf '%-18s %s (see %s)' "$name" "failed: $(tail -1 "$log")" "$log")")
  fi
done

echo
printf '%-18s %9s %9s %8s %9s %8s %8s %6s %6s\n' condition "rms mm" "meas. mm" "filled%" \
  "cover%" "drift mm" "endo mm" "mm/s" "sec"
for row in "${rows[@]}"; do echo "$row"; done
echo "sessions, logs and error pictures: $out/<condition>/"
