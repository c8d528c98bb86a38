#!/usr/bin/env bash
# `bench` under mpirun (issue 33, docs/distributed.md): each configuration's
# frames drawn by K ranks, one brick each, and composited onto rank 0, for K in
# KS, in one run: REPEAT rounds (default 3), each taking every K in turn, so that
# the Ks compare the same minutes of a noisy machine. Each is one
# `mpirun -np K cellproj bench --json` of MESH on PATHS × MODELS × SIZES (FRAMES
# timed frames each, turning the camera as one process's bench does). Prints a
# Markdown table of medians over the rounds, with their range: the frame (the
# slowest rank's draw, per frame), the composite, the wall time, tets/s and the
# load balance (the slowest rank's median frame over the ranks' mean); the raw
# JSON goes to OUTDIR.
# The ranks are not bound to cores (--bind-to none): on one machine they share its
# cores as the system schedules them, so K = 1 has every core, as one process does.
#
#   tools/distributed-bench.sh [OUTDIR]
#   CELLPROJ_BIN (a build with --features mpi), KS="1 2 3 4", MESH=cube:40,
#   PATHS=modern, MODELS="emission,volume", SIZES="256x256,512x512", FRAMES=10,
#   REPEAT=3
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath -m "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
out=$(realpath -m "${1:-$(mktemp -d)}")
ks=${KS:-1 2 3 4}
mesh=${MESH:-cube:40}
paths=${PATHS:-modern}
models=${MODELS:-emission,volume}
sizes=${SIZES:-256x256,512x512}
frames=${FRAMES:-10}
repeat=${REPEAT:-3}
[[ $repeat =~ ^[1-9][0-9]*$ ]] || { echo "distributed-bench: REPEAT must be a positive integer, not '$repeat'" >&2; exit 2; }
[[ $frames =~ ^[1-9][0-9]*$ ]] || { echo "distributed-bench: FRAMES must be a positive integer, not '$frames'" >&2; exit 2; }
[[ -x $bin ]] || { echo "distributed-bench: no binary at $bin (cargo build --release --features mpi)" >&2; exit 2; }
command -v mpirun >/dev/null || { echo "distributed-bench: no mpirun (tools/setup.sh installs Open MPI)" >&2; exit 2; }
mkdir -p "$out"
for r in $(seq 1 "$repeat"); do
  for k in $ks; do
    echo "distributed-bench: round $r, K=$k, $mesh, $paths, $models, $sizes" >&2
    timeout 1800 mpirun --allow-run-as-root --oversubscribe --bind-to none -np "$k" \
      "$bin" bench --synthetic "$mesh" --paths "$paths" --models "$models" \
      --sizes "$sizes" --frames "$frames" --json >"$out/bench_${k}_$r.json"
  done
done
python3 - "$out" "$ks" "$repeat" <<'PY'
import json, statistics, sys
out, ks, repeat = sys.argv[1], sys.argv[2].split(), int(sys.argv[3])
reports = {(k, r): json.load(open(f"{out}/bench_{k}_{r}.json"))
           for k in ks for r in range(1, repeat + 1)}
first = reports[(ks[0], 1)]
h = first["host"]
print(f"{first['rows'][0]['scene']}, {first['device']} ({first['driver']}); host: {h['cpu']} "
      f"({h.get('cpu_id', '')}), {h['cores']} cores; K ranks share them; "
      f"{first['rows'][0]['frames']} frames a row; medians of {repeat} rounds (range)")
print()
print("| path | model | size | K | frame ms | composite ms | wall ms | tets/s | MB sent | balance |")
print("|---|---|---|---|---|---|---|---|---|---|")
def cell(v, fmt):
    m = statistics.median(v)
    return f"{m:{fmt}}" if len(v) == 1 else f"{m:{fmt}} ({min(v):{fmt}}–{max(v):{fmt}})"
def balance(x):
    d = x["rank_draw_ms"]
    busy = [v for v in d if v > 0]
    return max(d) / statistics.mean(busy)
keys = [(x["path"], x["model"], tuple(x["size"])) for x in first["rows"]]
for key in keys:
    for k in ks:
        rows = [x for r in range(1, repeat + 1) for x in reports[(k, r)]["rows"]
                if (x["path"], x["model"], tuple(x["size"])) == key]
        col = lambda f: [f(x) for x in rows]
        print(f"| {key[0]} | {key[1]} | {key[2][0]}×{key[2][1]} | {k} "
              f"| {cell(col(lambda x: x['draw_ms_median']), '.0f')} "
              f"| {cell(col(lambda x: x['composite_ms']), '.2f')} "
              f"| {cell(col(lambda x: x['wall_ms_median']), '.0f')} "
              f"| {statistics.median(col(lambda x: x['tets_per_s'])):,.0f} "
              f"| {rows[0]['composite_bytes'] / 1e6:.1f} "
              f"| {cell(col(balance), '.2f')} |")
PY
