#!/usr/bin/env bash
# Frames in flight, measured: each path's wall time per frame one frame at a time
# (`bench --frames-in-flight 1`) against two in flight (the default), on Bluntfin at
# 16² and 512², in runs that alternate the two R times (a run is one configuration's
# frames back to back: frames in flight do not cross configurations); then the viewer's
# presented frames per second against bench's frame rate for the same scene, path and
# size (the viewer under Xvfb, `view --frames`, its title's fps).
#
#   tools/in-flight-study.sh [R] [OUTDIR]     (R default 3; raw JSON and titles in OUTDIR)
#   CELLPROJ_BIN, DATA as for tools/reproduce.sh
# Prints the Markdown tables on stdout.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath -m "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
data=$(realpath -m "${DATA:-$root/../shared/data}")
reps=${1:-3}
out=$(realpath -m "${2:-$(mktemp -d)}")
mkdir -p "$out"
bluntfin=(--mesh bluntfinxyz.bin --solution bluntfinq.bin --scalar density)
cd "$data"
for r in $(seq 1 "$reps"); do
  for size in 16x16 512x512; do
    for depth in 1 2; do
      for m in "emission legacy-i16,modern,compute" "volume legacy-i16,modern"; do
        set -- $m
        echo "in-flight: rep $r, $size, $1, $depth in flight" >&2
        "$bin" bench "${bluntfin[@]}" --models "$1" --paths "$2" --sizes "$size" --frames 8 \
          --warmup 2 --no-ceiling --frames-in-flight "$depth" --json \
          >"$out/bench_${1}_${size}_${depth}_$r.json"
      done
    done
  done
done
# The viewer beside bench: modern and compute emission, legacy-i16 volume, 512².
for r in $(seq 1 "$reps"); do
  for pm in "modern emission" "compute emission" "legacy volume"; do
    set -- $pm
    vpath=$1
    extra=()
    if [[ $1 == legacy ]]; then vpath=legacy-i16; extra=(--vertex-format i16); fi
    echo "in-flight: rep $r, view $1 $2" >&2
    xvfb-run -a -s "-screen 0 1024x768x24" "$bin" view "${bluntfin[@]}" --path "$1" --model "$2" \
      "${extra[@]}" --size 512x512 --frames 24 2>&1 | grep '^title:' >"$out/view_${1}_${2}_$r.txt"
    "$bin" bench "${bluntfin[@]}" --models "$2" --paths "$vpath" --sizes 512x512 --frames 8 \
      --warmup 2 --no-ceiling --json >"$out/bench_view_${1}_${2}_$r.json"
  done
done
python3 - "$out" "$reps" <<'PY'
import json, re, statistics, sys, glob, os
out, reps = sys.argv[1], int(sys.argv[2])
def rows(f):
    d = json.load(open(f))
    return d["rows"] if isinstance(d, dict) else d
host = None
t = {}
for f in glob.glob(f"{out}/bench_*_*_*_*.json"):
    base = os.path.basename(f)[6:-5].split("_")
    if base[0] == "view":
        continue
    model, size, depth, r = base
    for x in rows(f):
        host = host or x.get("host")
        dev = x.get("device")
        t.setdefault((x["path"], model, size), {}).setdefault(int(depth), []).append(x["wall_ms_median"])
cpu = host["cpu"] if host else "?"
print(f"Machine: {cpu}, {host['cores'] if host else '?'} cores; device {dev}.")
print()
print("| path | model | size | wall ms, 1 at a time | wall ms, 2 in flight | saved ms a frame | ratio |")
print("|---|---|---|---|---|---|---|")
def span(v):
    return f"{statistics.median(v):.1f} ({min(v):.1f}–{max(v):.1f})"
for (path, model, size), d in sorted(t.items(), key=lambda k: (k[0][2] != "16x16", k[0][1], k[0][0])):
    a, b = d.get(1, []), d.get(2, [])
    if not a or not b:
        continue
    saved = [x - y for x, y in zip(a, b)]
    ratio = [y / x for x, y in zip(a, b)]
    print(f"| {path} | {model} | {size} | {span(a)} | {span(b)} | {span(saved)} | {span(ratio)} |")
print()
print("| path | model | size | viewer fps (title) | bench frames/s (1000 / wall ms) | viewer / bench |")
print("|---|---|---|---|---|---|")
for pm in ["modern emission", "compute emission", "legacy volume"]:
    p, m = pm.split()
    fps, rate = [], []
    for r in range(1, reps + 1):
        txt = open(f"{out}/view_{p}_{m}_{r}.txt").read()
        g = re.search(r"([0-9.]+) fps", txt)
        if g:
            fps.append(float(g.group(1)))
        for x in rows(f"{out}/bench_view_{p}_{m}_{r}.json"):
            rate.append(1000.0 / x["wall_ms_median"])
    if fps and rate:
        ratio = [a / b for a, b in zip(fps, rate)]
        print(f"| {p} | {m} | 512x512 | {span(fps)} | {span(rate)} | {span(ratio)} |")
PY
