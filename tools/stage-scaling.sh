#!/usr/bin/env bash
# Linear cost (issue 32): the per-cell cost of each one-time stage from cube:16 to
# cube:N (default 180), from `render --json` of sorted volume on the modern path at
# 64² (the stages the largest mesh pays most for): reading (building the mesh and its
# checks: `load` less `adjacency`), the face adjacency (`adjacency`), the visibility
# sort's set-up (its face orientations and the convexity test: `faces`), the modern
# layout written into the device's memory with what is left to upload (`layout` +
# `upload`), one sort of the cells (SORT: mpvo, the default, or centroid, the CPU
# radix sort of their centroid depths), each apart from the first touch of the fresh
# memory it takes, which has rows of its own: the mesh's arrays (`load_first_touch`)
# and the device's memory where it is the host's, with the sort's set-up arrays and the
# rooms it keeps from frame to frame (`first_touch`; builds up to 4c7d067 counted the
# set-up's arrays in the set-up). That is the system giving fresh pages, which on a
# virtual machine can cost more past what the guest holds (tools/first-touch.py);
# earlier builds counted it in the stages, and the device memory's rate in GB/s is
# printed below the table. Each size runs REPEAT times; a stage's cost is the median,
# and the ratio of the largest to the smallest per-cell median comes with its range
# over the runs.
#
# Each stage also gets the line through its medians that a user would predict with,
# fixed ms + µs a cell (least squares in relative terms, so the small meshes count as
# much as the large), with the largest miss of that line at any size.
#
# RAYON_NUM_THREADS=1 runs every stage on one thread (the header says so): the
# algorithms' own scaling, without the cost of waking a second processor.
#
#   tools/stage-scaling.sh [OUTDIR]     (raw JSON in OUTDIR; Markdown on stdout)
#   CELLPROJ_BIN as for tools/reproduce.sh; SIZES="16 44 88 180" the cubes; REPEAT=3;
#   SORT=mpvo; REUSE=1 tables the rows already in OUTDIR instead of rendering them
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath -m "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
out=$(realpath -m "${1:-$(mktemp -d)}")
sizes=${SIZES:-16 44 88 180}
repeat=${REPEAT:-3}
sort=${SORT:-mpvo}
[[ $sort == mpvo || $sort == centroid ]] || { echo "stage-scaling: SORT must be mpvo or centroid, not '$sort'" >&2; exit 2; }
[[ $repeat =~ ^[1-9][0-9]*$ ]] || { echo "stage-scaling: REPEAT must be a positive integer, not '$repeat'" >&2; exit 2; }
reuse=${REUSE:-0}
[[ $reuse == 0 || $reuse == 1 ]] || { echo "stage-scaling: REUSE must be 0 or 1, not '$reuse'" >&2; exit 2; }
[[ $reuse == 1 ]] || mkdir -p "$out"
for r in $(seq 1 "$repeat"); do
  for n in $sizes; do
    if [[ $reuse == 1 ]]; then
      [[ -s $out/cube_${n}_$r.json ]] || { echo "stage-scaling: REUSE=1 but $out/cube_${n}_$r.json is missing" >&2; exit 2; }
      continue
    fi
    echo "stage-scaling: cube:$n, run $r of $repeat" >&2
    "$bin" render --synthetic "cube:$n" --scalar lin --path modern --model volume --sort "$sort" --sort-device cpu \
      --size 64x64 --view 30,25 --json >"$out/cube_${n}_$r.json"
  done
done
python3 - "$out" "$repeat" "$sort" "${RAYON_NUM_THREADS:-}" $sizes <<'PY'
import json, statistics, sys
out, repeat, sort, threads, sizes = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5:]
runs = {n: [json.load(open(f"{out}/cube_{n}_{r}.json")) for r in range(1, repeat + 1)] for n in sizes}
first = runs[sizes[0]][0]
h = first["host"]
print(f"sorted volume, modern, 64², {first['device']}; host: {h['cpu']} ({h.get('cpu_id', '')}), "
      f"{h['cores']} cores" + (f", RAYON_NUM_THREADS={threads}" if threads else "") + f"; median of {repeat} runs a size")
print()
stages = [("reading: the mesh and its checks", [("cpu_ms", "load"), ("cpu_ms", "adjacency", -1)]),
          ("the face adjacency", [("cpu_ms", "adjacency")]),
          ("the first touch of the mesh's arrays: the system's", [("cpu_ms", "load_first_touch")]),
          ("the sort's set-up: face orientations, convexity test", [("cpu_ms", "faces")]),
          ("the modern layout, written in place, and the upload", [("cpu_ms", "layout"), ("gpu_ms", "upload")]),
          ("the first touch of the device memory, the sort's set-up arrays and kept rooms: the system's", [("cpu_ms", "first_touch")]),
          ("one MPVO sort" if sort == "mpvo" else "one centroid radix sort", [("cpu_ms", "sort")])]
def per_cell(row, parts):
    # Each part: where, key and a sign (added unless -1); a build without the
    # key has no figure for the row.
    ms = [(row.get(p[0], {}).get(p[1]), p[2] if len(p) > 2 else 1) for p in parts]
    return None if any(m is None for m, _ in ms) else sum(m * k for m, k in ms) * 1e3 / row["tets"]
def line(points):
    # t = a + b n through (n, t), least squares in t's relative terms: each row
    # weighted 1/t, so that every size counts alike. Returns a (ms), b (µs a
    # cell) and the largest |line / t - 1|.
    w = [1 / t for _, t in points]
    sw, sn, st = sum(x * x for x in w), sum(x * x * n for x, (n, _) in zip(w, points)), sum(x * x * t for x, (_, t) in zip(w, points))
    snn = sum(x * x * n * n for x, (n, _) in zip(w, points))
    snt = sum(x * x * n * t for x, (n, t) in zip(w, points))
    det = sw * snn - sn * sn
    if det == 0:
        return None
    a, b = (snn * st - sn * snt) / det, (sw * snt - sn * st) / det
    return a, b * 1e3, max(abs((a + b * n) / t - 1) for n, t in points)
print("| stage (µs a cell) | " + " | ".join(f"cube:{n} ({runs[n][0]['tets']:,})" for n in sizes)
      + " | largest / smallest (range) | fixed ms + µs a cell (largest miss) |")
print("|---|" + "---|" * (len(sizes) + 2))
for label, parts in stages:
    per = {n: [p for p in (per_cell(r, parts) for r in runs[n]) if p is not None] for n in sizes}
    med = {n: statistics.median(v) for n, v in per.items() if v}
    cells = [f"{med[n]:.3f}" if n in med else "—" for n in sizes]
    if len(med) > 1:
        hi, lo = max(med, key=med.get), min(med, key=med.get)
        ratio = (f"{med[hi] / med[lo]:.2f} ({min(per[hi]) / max(per[lo]):.2f}–"
                 f"{max(per[hi]) / min(per[lo]):.2f}), largest at cube:{hi}")
    else:
        ratio = "—"
    fit = line([(runs[n][0]["tets"], med[n] * runs[n][0]["tets"] / 1e3) for n in sizes if n in med]) if len(med) > 2 else None
    fit = f"{fit[0]:.2f} + {fit[1]:.3f} ({fit[2] * 100:.0f}%)" if fit else "—"
    print(f"| {label} | " + " | ".join(cells) + f" | {ratio} | {fit} |")
# The first touch's time a GB of device memory (the sort's kept rooms add 11 bytes a
# cell, MPVO's, or 20, the centroid sort's, to its 167 or so).
rates = []
for n in sizes:
    r = [x["cpu_ms"]["first_touch"] / (x["device_bytes"] / 1e9) / 1e3 for x in runs[n] if x.get("cpu_ms", {}).get("first_touch", 0) > 0]
    if r:
        rates.append(f"cube:{n} ({runs[n][0]['device_bytes'] / 1e9:.2f} GB) {statistics.median(r):.2f}")
if rates:
    print()
    print("The first touch, seconds a GB of device memory (median; the sort's kept rooms add "
          "7% (MPVO) or 12% (centroid) to the bytes): " + "; ".join(rates) + ".")
PY
