#!/usr/bin/env bash
# The seed study (docs/training.md, "Seed study"): both modes trained with seeds 0, 1 and 2 at the
# shortened schedule of schedule-seed-S.json, one run after the other, each resumable: run this
# again after an interruption and it continues where it stopped (a finished run is skipped).
# Run folders: $FSP_CACHE_DIR/runs/seed-study/<mode>-s<seed> (default ~/.cache/fisheye-superpoint).
# Then it evaluates all six networks together on the development split (the former test split)
# with the seed comparison, into data/seed-study/eval-dev/.
set -euo pipefail
cd "$(dirname "$0")/../.."
runs="${FSP_CACHE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/fisheye-superpoint}/runs/seed-study"
mkdir -p "$runs"
for s in 0 1 2; do
  for mode in fisheye homographic; do
    out="$runs/$mode-s$s"
    [ -f "$out/DONE" ] && continue
    resume=()
    [ -f "$out/config.json" ] && resume=(--resume)
    echo "seed study: $mode seed $s ${resume[*]:-}"
    cargo xtask train --config "data/seed-study/schedule-seed-$s.json" --mode "$mode" \
      --magicpoint data/magicpoint/magicpoint.safetensors --out "$out" "${resume[@]}" --quiet
    touch "$out/DONE"
  done
done
methods="fast,harris,sift"
pairs=""
for s in 0 1 2; do
  methods="$methods,fsp-s$s=$runs/fisheye-s$s/round-2/superpoint/superpoint.safetensors"
  methods="$methods,sp-s$s=$runs/homographic-s$s/round-2/superpoint/superpoint.safetensors"
  pairs="${pairs:+$pairs,}fsp-s$s:sp-s$s"
done
cargo xtask eval-robotcar --methods "$methods" --compare-seeds "$pairs" --figures 0 \
  --out data/seed-study/eval-dev
