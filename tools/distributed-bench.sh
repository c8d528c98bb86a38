#!/usr/bin/env bash
# `bench` under mpirun (issue 33, docs/distributed.md): each configuration's
# frames drawn by K ranks, one brick each, and composited onto rank 0, for K in
# KS, in one run. Each K is one `mpirun -np K cellproj bench --json` of MESH on
# PATHS × MODELS × SIZES (FRAMES timed frames each, turning the camera as one
# process's bench does). Prints a Markdown table: the slowest rank's frame and the
# ranks' range, the composite, the wall time, tets/s and the load balance (the
# slowest rank's median frame over the ranks' mean); the raw JSON goes to OUTDIR.
# The ranks are not bound to cores (--bind-to none): on one machine they share its
# cores as the system schedules them, so K = 1 has every core, as one process does.
#
#   tools/distributed-bench.sh [OUTDIR]
#   CELLPROJ_BIN (a build with --features mpi), KS="1 2 3 4", MESH=cube:40,
#   PATHS=modern, MODELS="emission,volume", SIZES="256x256,512x512", FRAMES=10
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
[[ $frames =~ ^[1-9][0-9]*$ ]] || { echo "distributed-bench: FRAMES must be a positive integer, not '$frames'" >&2; exit 2; }
[[ -x $bin ]] || { echo "distributed-bench: no binary at $bin (cargo build --release --features mpi)" >&2; exit 2; }
command -v mpirun >/dev/null || { echo "distributed-bench: no mpirun (tools/setup.sh installs Open MPI)" >&2; exit 2; }
mkdir -p "$out"
for k in $ks; do
  echo "distributed-bench: K=$k, $mesh, $paths, $models, $sizes" >&2
  timeout 1800 mpirun --allow-run-as-root --oversubscribe --bind-to none -np "$k" \
    "$bin" bench --synthetic "$mesh" --paths "$paths" --models "$models" \
    --sizes "$sizes" --frames "$frames" --json >"$out/bench_$k.json"
done
python3 - "$out" "$ks" <<'PY'
import json, statistics, sys
out, ks = sys.argv[1], sys.argv[2].split()
reports = {k: json.load(open(f"{out}/bench_{k}.json")) for k in ks}
first = reports[ks[0]]
h = first["host"]
print(f"{first['rows'][0]['scene']}, {first['device']} ({first['driver']}); host: {h['cpu']} "
      f"({h.get('cpu_id', '')}), {h['cores']} cores; K ranks oversubscribed on them; "
      f"medians of {first['rows'][0]['frames']} frames")
print()
print("| path | model | size | K | slowest rank's frame ms | ranks' frames ms | composite ms "
      "| wall ms | tets/s | MB sent | balance |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
keys = [(r["path"], r["model"], tuple(r["size"])) for r in first["rows"]]
for key in keys:
    for k in ks:
        rows = [r for r in reports[k]["rows"] if (r["path"], r["model"], tuple(r["size"])) == key]
        if not rows:
            continue
        r = rows[0]
        d = r["rank_draw_ms"]
        busy = [x for x in d if x > 0]
        balance = max(d) / statistics.mean(busy) if busy else float("nan")
        print(f"| {key[0]} | {key[1]} | {key[2][0]}×{key[2][1]} | {k} | {r['draw_ms_median']:.1f} "
              f"| {min(d):.1f}–{max(d):.1f} | {r['composite_ms']:.2f} | {r['wall_ms_median']:.1f} "
              f"| {r['tets_per_s']:,.0f} | {r['composite_bytes'] / 1e6:.1f} | {balance:.2f} |")
PY
