#!/usr/bin/env bash
# Byte-identity check of a refactor: runs one fixed, seeded sequence of commands with two `fsp`
# binaries and compares what they wrote.
#
#   bash xtask/same_outputs.sh BEFORE_FSP AFTER_FSP WORKDIR
#   bash xtask/same_outputs.sh BEFORE_FSP - WORKDIR     (only record BEFORE_FSP's outputs)
#
# The sequence (CPU, fp32, one thread; about 10 minutes per binary on 2 idle cores): `demo` with
# tiny budgets (both training modes on the demo fisheye set, then eval-robotcar and bench-hpatches
# on the sample data), `train --stage all` (MagicPoint trained first, then both rounds), `detect` on
# the fixture photographs (`../shared/fixtures`, skipped when absent) and `match` of two test frames
# with the demo's fisheye network. A binary's outputs are kept under WORKDIR with its checksum, so
# comparing a new binary with the same old one runs only the new one. Weights, npz, PNG and CSV files must be byte-identical; JSON and JSON-lines
# files must be equal once the fields that hold wall-clock times, speeds and the binary's own path
# are removed; Markdown reports once their timing lines are removed. Prints each difference and
# exits non-zero when there is one.
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: $0 BEFORE_FSP AFTER_FSP|- WORKDIR" >&2; exit 2; }
before=$(realpath "$1"); after=$2; work=$(realpath -m "$3")
[ "$after" = - ] || after=$(realpath "$after")
root=$(cd "$(dirname "$0")/.." && pwd)
fixtures="$root/../shared/fixtures"
command -v jq >/dev/null || { echo "same_outputs.sh needs jq" >&2; exit 2; }
# one thread everywhere: rayon, OpenMP/MKL inside libtorch
export RAYON_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

run_all() { # FSP OUT
    local fsp=$1 out=$2
    rm -rf "$out"; mkdir -p "$out"
    cat > "$out/tiny.json" <<'JSON'
{"rounds": 2,
 "magicpoint": {"steps": 3, "batch": 2, "checkpoint_every": 2, "threads": 1, "eval": {"count": 4}},
 "adaptation": {"num": 3, "batch": 2},
 "detector": {"steps": 2, "batch": 1},
 "superpoint": {"steps": 3, "batch": 1, "checkpoint_every": 2, "bank_warps": 8, "threads": 1,
                "validation": {"every": 2, "images": 2}}}
JSON
    (cd "$out" && "$fsp" demo --out demo --config tiny.json --device cpu --precision fp32 --quiet \
        > demo.stdout 2> demo.stderr) || echo "demo: exit $?" >> "$out/status"
    # the whole pipeline once more, MagicPoint trained first (the demo labels with the committed one)
    (cd "$out" && "$fsp" train --stage all --preset demo --mode homographic --config tiny.json \
        --device cpu --precision fp32 --quiet --out train > train.stdout 2> train.stderr) || echo "train: exit $?" >> "$out/status"
    if [ -d "$fixtures" ]; then
        (cd "$out" && "$fsp" detect --device cpu --precision fp32 --quiet \
            --image "$fixtures/woodscape/front.jpg" --image "$fixtures/realfisheye/double-sphere/sample.jpg" \
            --out detect --viz detect-viz > detect.stdout 2> detect.stderr) || echo "detect: exit $?" >> "$out/status"
    fi
    # the demo's fisheye network on two frames of its test split, verified by a fundamental matrix
    local frames; frames=$(find "$out/demo/fisheye" -name superpoint.safetensors | sort | tail -1)
    local test="${FSP_CACHE_DIR:-$HOME/.cache/fisheye-superpoint}/fisheye-set-demo/test/mono_left"
    (cd "$out" && "$fsp" match --device cpu --precision fp32 --quiet --verify fundamental \
        --weights "$frames" --image "$(ls "$test"/*.png | sed -n 1p)" --image "$(ls "$test"/*.png | sed -n 4p)" \
        --out match > match.stdout 2> match.stderr) || echo "match: exit $?" >> "$out/status"
}

# A text output with the run's own folder (WORKDIR/before or WORKDIR/after) written as ROOT; JSON
# without the fields that hold times, speeds and the command line, keys sorted; JSON lines without
# their seconds; Markdown without its time lines.
TIMING='seconds|_s$|per_s|wall|elapsed|^time|fsp_version|command|libtorch_threads'
normalised() { # FILE
    local text; text=$(sed -e "s#$work/before#ROOT#g" -e "s#$work/after#ROOT#g" "$1")
    case "$1" in
        *.json) jq -S "walk(if type == \"object\" then with_entries(select(.key | test(\"$TIMING\") | not)) else . end)" <<< "$text" ;;
        *.jsonl) jq -S -c 'del(.step_seconds, .data_wait_seconds, .gen_seconds)' <<< "$text" ;;
        *.md) grep -viE 'second|[0-9] s\b|time|/s\b' <<< "$text" || true ;;
        *) printf '%s\n' "$text" ;;
    esac
}

# each binary's outputs are kept with the binary's checksum: a rerun reuses them
run_once() { # FSP OUT
    local sum; sum=$(sha256sum "$1" | cut -d' ' -f1)
    if [ "$(cat "$2/.fsp-sha256" 2>/dev/null)" != "$sum" ]; then
        run_all "$1" "$2"
        echo "$sum" > "$2/.fsp-sha256"
    fi
}
run_once "$before" "$work/before"
[ "$after" != - ] || { echo "recorded $work/before"; exit 0; }
run_once "$after" "$work/after"

status=0
cd "$work/before"
while IFS= read -r -d '' f; do
    b="$work/before/$f"; a="$work/after/$f"
    case "$f" in ./.fsp-sha256|*.stdout|*.stderr|./tiny.json|*/timing.json) continue ;; esac
    if [ ! -e "$a" ]; then echo "only before: $f"; status=1; continue; fi
    case "$f" in
        *.json|*.jsonl|*.md|*.csv|./status) diff -q <(normalised "$b") <(normalised "$a") >/dev/null ;;
        *) cmp -s "$b" "$a" ;;
    esac || { echo "differs: $f"; status=1; }
done < <(find . -type f -print0 | sort -z)
while IFS= read -r -d '' f; do
    [ -e "$work/before/$f" ] || { echo "only after: $f"; status=1; }
done < <(cd "$work/after" && find . -type f -print0 | sort -z)
files=$(find . -type f | wc -l)
if [ $status -eq 0 ]; then echo "same outputs: $files files compared"; else echo "outputs differ"; fi
exit $status
