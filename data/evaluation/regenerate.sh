#!/usr/bin/env bash
# Regenerate every committed benchmark report of this folder with the current code and the shipped
# networks (run from anywhere; it works in the repository root). The WoodScape reports need the
# fixture photograph: FIXTURES (default: the checkout's sibling shared/fixtures). The sealed split
# is not evaluated here: its one evaluation per shipped model is logged in SEALED.md.
set -euo pipefail
cd "$(dirname "$0")/../.."
fixtures="${FIXTURES:-../shared/fixtures}"
nets="fisheye-superpoint=data/fisheye-superpoint/fisheye-superpoint.safetensors"
nets="$nets,superpoint=data/superpoint-homographic/superpoint-homographic.safetensors"
vs_classical=(--compare fisheye-superpoint:superpoint --compare fisheye-superpoint:fast
  --compare fisheye-superpoint:shi --compare fisheye-superpoint:sift --compare fisheye-superpoint:orb
  --compare superpoint:fast --compare superpoint:shi --compare superpoint:orb)
x() { echo "+ cargo xtask $*" >&2; cargo xtask "$@" --quiet; }

# relative pose (beyond the paper): 100 motion + 50 rig pairs rendered from the development split's
# photographs at 512², built into the cache on first use
x eval-pose --methods sift,orb,superpoint,fisheye-superpoint --compare fisheye-superpoint:superpoint \
  --compare fisheye-superpoint:sift --figures 0 --out data/evaluation/eval-pose
# the development split (the former test split): 300 pictures, repeatability at 256², M_c at 512²
x eval-robotcar --methods "fast,harris,shi,sift,orb,$nets" "${vs_classical[@]}" --out data/evaluation/eval-test
# an even sample of 100 of them, M_c at the training size 256²
x eval-robotcar --count 100 --match-side 256 --methods "sift,orb,$nets" \
  --compare fisheye-superpoint:superpoint --figures 0 --out data/evaluation/eval-test-256
# the WoodScape front-camera photograph: its centred square, and the whole frame padded
woodscape=(--images "$fixtures/woodscape" --camera "$fixtures/woodscape/front.json")
x eval-robotcar "${woodscape[@]}" --methods "fast,harris,shi,sift,orb,$nets" "${vs_classical[@]}" \
  --figures 0 --out data/evaluation/eval-woodscape
x eval-robotcar "${woodscape[@]}" --crop none --methods "harris,sift,orb,$nets" \
  --compare fisheye-superpoint:superpoint --figures 0 --out data/evaluation/eval-woodscape-uncropped
# the HPatches-layout sample set
x bench-hpatches --methods "fast,harris,shi,sift,orb,$nets" --compare fisheye-superpoint:superpoint \
  --figures 0 --out data/evaluation/eval-hpatches

# Committed reports name no machine's folders: the cache is written <cache>, the fixtures
# <fixtures>, the checkout's own files relative to its root.
cache="${FSP_CACHE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/fisheye-superpoint}"
fx="$(cd "$fixtures" && pwd -P)"
root="$(pwd -P)"
for d in eval-pose eval-test eval-test-256 eval-woodscape eval-woodscape-uncropped eval-hpatches; do
  for f in data/evaluation/$d/report.md data/evaluation/$d/report.json data/evaluation/$d/pairs.csv; do
    if [ -f "$f" ]; then sed -i -e "s#$cache#<cache>#g" -e "s#$fx#<fixtures>#g" -e "s#$root/##g" "$f"; fi
  done
done
