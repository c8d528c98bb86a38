#!/usr/bin/env bash
# Two builds of cellproj on the same bench command, their runs alternating
# (A B B A A B …), so that "no slower than before" is a ratio taken within the same
# minutes on the same processor: for each path and size, each build's median
# draw time (GPU timestamps) and wall time over the rounds, the ratio new / old
# of each round with its range, and, where the rows have them, each build's
# of_emission and sort ms.
#
#   tools/build-ab.sh OLD_REV OUTDIR BENCH_ARGS...   (Markdown on stdout, raw JSON in OUTDIR)
#   NEW_BIN (default: this checkout's release binary, as tools/reproduce.sh finds it);
#   ROUNDS=3; DATA as for tools/reproduce.sh (the bench runs from the data's folder).
#   OLD_REV is built once in a worktree under ${AB_ROOT:-/var/tmp/cellproj-ab}/REV
#   with its own target folder (the build is kept for the next call).
#
# Example (issue 30's "on any machine, no slower than today", fd2a927 the build
# before its first change to the modern path):
#   tools/build-ab.sh fd2a927 docs/results/ab --mesh bluntfinxyz.bin \
#     --solution bluntfinq.bin --scalar density --paths modern,compute \
#     --sizes 16x16,512x512 --frames 5 --warmup 1 --interleave
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
[[ $# -ge 3 ]] || { echo "usage: tools/build-ab.sh OLD_REV OUTDIR BENCH_ARGS..." >&2; exit 2; }
rev=$(git -C "$root" rev-parse --short "$1^{commit}" 2>/dev/null) ||
  { echo "build-ab: '$1' is not a commit of this repository" >&2; exit 2; }
out=$(realpath -m "$2")
shift 2
rounds=${ROUNDS:-3}
[[ $rounds =~ ^[1-9][0-9]*$ ]] || { echo "build-ab: ROUNDS must be a positive integer, not '$rounds'" >&2; exit 2; }
new=$(realpath -m "${NEW_BIN:-${CARGO_TARGET_DIR:-$root/target}/release/cellproj}")
[[ -x $new ]] || { echo "build-ab: no binary at $new (cargo build --release, or set NEW_BIN)" >&2; exit 2; }
data=$(realpath -m "${DATA:-$root/../shared/data}")
ab=${AB_ROOT:-/var/tmp/cellproj-ab}
tree=$ab/$rev
old=$ab/$rev-target/release/cellproj
if [[ ! -x $old ]]; then
  [[ -d $tree ]] || git -C "$root" worktree add -f --detach "$tree" "$rev" >&2
  echo "build-ab: building $rev (its own target folder, kept)" >&2
  (cd "$tree" && CARGO_TARGET_DIR=$ab/$rev-target cargo build --release >&2)
fi
newrev=$(git -C "$root" rev-parse --short HEAD)$(git -C "$root" diff --quiet HEAD -- src glsl build.rs Cargo.toml || echo "+changes")
mkdir -p "$out"
# ABBA: odd rounds old first, even rounds new first, so that whatever the second
# run of a round inherits (a warmer or a slower machine) falls on both builds.
for r in $(seq 1 "$rounds"); do
  order="old new"
  ((r % 2 == 0)) && order="new old"
  for side in $order; do
    bin=$old
    [[ $side == new ]] && bin=$new
    echo "build-ab: round $r of $rounds, $side" >&2
    (cd "$data" && "$bin" bench "$@" --json >"$out/${side}_$r.json" 2>"$out/${side}_$r.log")
  done
done
python3 - "$out" "$rounds" "$rev" "$newrev" <<'PY'
import json, statistics, sys
out, rounds, rev, newrev = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
def rows(side, r):
    d = json.load(open(f"{out}/{side}_{r}.json"))
    return d["rows"] if isinstance(d, dict) else d
t, host, dev = {}, None, None
for r in range(1, rounds + 1):
    for side in ("old", "new"):
        for x in rows(side, r):
            if x.get("error"):
                continue
            host = host or x.get("host")
            dev = dev or f"{x.get('device')} ({x.get('driver')})"
            size = "×".join(str(v) for v in x["size"]) if isinstance(x["size"], list) else x["size"]
            key = (x["scene"], x["path"], x["model"], size)
            t.setdefault(key, {}).setdefault(side, {})[r] = (x["draw_ms_median"], x.get("wall_ms_median"),
                                                             x.get("of_emission"), x.get("sort_ms_median"))
cpu = f"{host['cpu']} ({host['cpu_id']}), {host['cores']} cores" if host else "?"
print(f"Old {rev}, new {newrev}; {rounds} rounds alternating (ABBA); host {cpu}; device {dev}.")
print()
print(f"| scene | path | model | size | draw ms {rev} | draw ms {newrev} | new / old (draw) | wall ms {rev} | wall ms {newrev} | new / old (wall) "
      f"| of emission {rev} | of emission {newrev} | sort ms {rev} | sort ms {newrev} |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
def span(v, d=1):
    return f"{statistics.median(v):.{d}f} ({min(v):.{d}f}–{max(v):.{d}f})" if v else "–"
for key, s in t.items():
    o, n = s.get("old", {}), s.get("new", {})
    both = [r for r in o if r in n]
    if not both:
        continue
    cols = []
    for i in (0, 1):
        a = [o[r][i] for r in both if o[r][i] is not None]
        b = [n[r][i] for r in both if n[r][i] is not None]
        q = [n[r][i] / o[r][i] for r in both if o[r][i] and n[r][i] is not None]
        cols += [span(a), span(b), span(q, 2)]
    for i, d in ((2, 3), (3, 1)):  # of emission, sort ms: each build's median (range)
        cols += [span([s[r][i] for r in both if s[r][i] is not None], d) for s in (o, n)]
    print(f"| {' | '.join(key)} | " + " | ".join(cols) + " |")
PY
