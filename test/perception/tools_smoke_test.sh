#!/usr/bin/env bash
# Smoke test of the two perception tools, end to end on a simulator frame:
#   magpie_eval_detection --samples  -> colour sample image + camera_info.yaml + fit command
#   magpie_tune_colors --fit         -> colors.yaml fitted to the renderer
#   magpie_tune_colors --json        -> every sample disc detected, on the ground (|z| < 2 cm)
#   magpie_eval_detection --report   -> the report has every key the issue asks for
# usage: tools_smoke_test.sh <magpie_eval_detection> <magpie_tune_colors> <work dir>
set -euo pipefail
eval_bin=$1
tune_bin=$2
dir=$3
rm -rf "$dir" && mkdir -p "$dir"

cmd=$("$eval_bin" --seed 3 --samples "$dir/samples" --resolution 640x480 | tail -1)
[[ $cmd == magpie_tune_colors* ]] || { echo "no fit command printed: $cmd"; exit 1; }
cmd=${cmd/magpie_tune_colors/$tune_bin}
cmd=${cmd/--write-colors colors.yaml/--write-colors $dir/colors.yaml}
eval "$cmd" > "$dir/fit.log"
grep -q "name: yellow" "$dir/colors.yaml" || { echo "fit did not write yellow"; exit 1; }

"$tune_bin" --input "$dir/samples/color_samples.png" --colors "$dir/colors.yaml" \
  --out "$dir/out" --camera-info "$dir/samples/camera_info.yaml" --altitude 3 \
  --json "$dir/detections.jsonl" > "$dir/tune.log"
[[ -s "$dir/out/color_samples_overlay.png" ]] || { echo "no overlay"; exit 1; }
[[ -s "$dir/out/color_samples_mask.png" ]] || { echo "no mask"; exit 1; }
discs=$(grep -o "fit [a-z]*" "$dir/fit.log" | wc -l)
lines=$(wc -l < "$dir/detections.jsonl")
echo "fitted $discs colour slices, $lines detections"
[[ $lines -ge 30 ]] || { echo "expected >= 30 detections, got $lines"; cat "$dir/tune.log"; exit 1; }
# Every detection on the ground: p_W z within 2 cm of 0.
bad=$(sed -E 's/.*"p_W": \[[^,]*, [^,]*, ([^]]*)\].*/\1/' "$dir/detections.jsonl" |
      awk '{ if ($1 > 0.02 || $1 < -0.02) n++ } END { print n + 0 }')
[[ $bad -eq 0 ]] || { echo "$bad detections off the ground"; exit 1; }

"$eval_bin" --seed 3 --frames 8 --resolution 640x480 --colors "$dir/colors.yaml" \
  --report "$dir/report.json" --plot "$dir/plot.png" > "$dir/eval.log"
for key in precision recall error_center_m_p95 error_border_m_p95 ms_per_frame \
           baseline_ms_per_frame speedup; do
  grep -q "\"$key\": " "$dir/report.json" || { echo "report lacks $key"; exit 1; }
done
[[ -s "$dir/plot.png" ]] || { echo "no plot"; exit 1; }
echo "ok"
