#!/usr/bin/env bash
# Sort-last compositing over MPI (issue 33): the composite's cost against the
# number of ranks K and the image size, for a commutative model (emission: sums)
# and the ordered one (sorted volume: `over`, ranks front to back), with MPI's
# reduce and with its reduce-scatter plus gather (CELLPROJ_COMPOSITE), alternated
# in one run. Each configuration is one `mpirun -np K cellproj render --json` of
# MESH (default cube:12) on the modern path; its `composite_ms` is rank 0's time of
# the composite after a barrier (every rank has drawn), `rank_draw_ms` each rank's
# frame. Prints a Markdown table of medians over REPEAT runs (default 3); the raw
# JSON goes to OUTDIR.
#
#   tools/composite-study.sh [OUTDIR]
#   CELLPROJ_BIN (a build with --features mpi), KS="1 2 3 4 7", SIZES="256 512 1024",
#   MODELS="emission volume", STRATEGIES="reduce reduce-scatter", MESH, REPEAT
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(realpath -m "${CELLPROJ_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
out=$(realpath -m "${1:-$(mktemp -d)}")
ks=${KS:-1 2 3 4 7}
sizes=${SIZES:-256 512 1024}
models=${MODELS:-emission volume}
strategies=${STRATEGIES:-reduce reduce-scatter}
mesh=${MESH:-cube:12}
repeat=${REPEAT:-3}
[[ $repeat =~ ^[1-9][0-9]*$ ]] || { echo "composite-study: REPEAT must be a positive integer, not '$repeat'" >&2; exit 2; }
[[ -x $bin ]] || { echo "composite-study: no binary at $bin (cargo build --release --features mpi)" >&2; exit 2; }
command -v mpirun >/dev/null || { echo "composite-study: no mpirun (tools/setup.sh installs Open MPI)" >&2; exit 2; }
mkdir -p "$out"
for r in $(seq 1 "$repeat"); do
  for size in $sizes; do
    for k in $ks; do
      for model in $models; do
        for s in $strategies; do
          echo "composite-study: run $r, ${size}², K=$k, $model, $s" >&2
          timeout 600 mpirun --allow-run-as-root --oversubscribe -np "$k" -x CELLPROJ_COMPOSITE="$s" \
            "$bin" render --synthetic "$mesh" --path modern --model "$model" --density 4 \
            --size "${size}x${size}" --view 30,20 --json \
            >"$out/${model}_${s}_${size}_${k}_$r.json" 2>/dev/null
        done
      done
    done
  done
done
python3 - "$out" "$repeat" "$mesh" "$ks" "$sizes" "$models" "$strategies" <<'PY'
import json, statistics, sys
out, repeat, mesh = sys.argv[1], int(sys.argv[2]), sys.argv[3]
ks, sizes, models, strategies = (a.split() for a in sys.argv[4:8])
def runs(m, s, size, k):
    return [json.load(open(f"{out}/{m}_{s}_{size}_{k}_{r}.json")) for r in range(1, repeat + 1)]
first = runs(models[0], strategies[0], sizes[0], ks[0])[0]
h = first["host"]
print(f"{mesh}, modern path, {first['device']}; host: {h['cpu']} ({h.get('cpu_id', '')}), "
      f"{h['cores']} cores; K ranks oversubscribed on them; median of {repeat} runs")
print()
print("| model | size | K | " + " | ".join(f"{s} ms" for s in strategies)
      + " | MB sent (" + strategies[0] + ") | slowest rank's frame ms |")
print("|---|---|---|" + "---|" * (len(strategies) + 2))
for m in models:
    for size in sizes:
        for k in ks:
            cells = []
            for s in strategies:
                rs = runs(m, s, size, k)
                c = [x["composite_ms"] for x in rs]
                cells.append(f"{statistics.median(c):.2f} ({min(c):.2f}–{max(c):.2f})")
            rs = runs(m, strategies[0], size, k)
            mb = rs[0]["composite_bytes"] / 1e6
            draw = statistics.median(max(x["rank_draw_ms"]) for x in rs)
            print(f"| {m} | {size}² | {k} | " + " | ".join(cells) + f" | {mb:.1f} | {draw:.1f} |")
PY
