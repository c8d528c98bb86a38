"""The tables of tools/in-flight-study.sh from its raw rows: OUTDIR REPS."""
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
cpu = f"{host['cpu']} ({host['cpu_id']}), {host['cores']} cores" if host else "?"
print(f"Machine: {cpu}; device {dev}.")
print()
print("| path | model | size | wall ms, 1 at a time | wall ms, 2 in flight | saved ms a frame | ratio |")
print("|---|---|---|---|---|---|---|")
def span(v, d=1):
    return f"{statistics.median(v):.{d}f} ({min(v):.{d}f}–{max(v):.{d}f})"
for (path, model, size), d in sorted(t.items(), key=lambda k: (k[0][2] != "16x16", k[0][1], k[0][0])):
    a, b = d.get(1, []), d.get(2, [])
    if not a or not b:
        continue
    saved = [x - y for x, y in zip(a, b)]
    ratio = [y / x for x, y in zip(a, b)]
    print(f"| {path} | {model} | {size} | {span(a)} | {span(b)} | {span(saved)} | {span(ratio, 2)} |")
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
        print(f"| {p} | {m} | 512x512 | {span(fps)} | {span(rate)} | {span(ratio, 2)} |")
