#!/usr/bin/env python3
"""The table of tools/big-mesh-study.sh: one row a run of cube:N.

    big_mesh_summary.py OUTDIR N

Per run: the wall time, the stages (load, layout, upload, sort, draw), the chunks and
buffers the data took (from the report's notes), the device bytes, the mesh's host
bytes, the peak resident memory, and whether the peak kept the bound of issue 32:
peak <= mesh + 1.5 x device buffers. A refused run shows its message."""
import json
import os
import re
import sys

out, n = sys.argv[1], sys.argv[2]
names = sorted(f[:-9] for f in os.listdir(out) if f.endswith(".run.json"))
order = ["modern", "compute", "legacy"]
names.sort(key=lambda s: (next((i for i, p in enumerate(order) if s.startswith(p)), 9), s))
GB = 1e9
host = None
rows = []
for name in names:
    run = json.load(open(os.path.join(out, name + ".run.json")))
    if run["rc"] != 0:
        err = open(os.path.join(out, name + ".err")).read().strip().splitlines()
        msg = next((l for l in reversed(err) if "error" in l), err[-1] if err else "")
        rows.append(f"| {name} | — | {run['wall_s']:.0f} | refused (exit {run['rc']}): {msg.replace('|', '/')} |||||||||")
        continue
    r = json.load(open(os.path.join(out, name + ".json")))
    host = host or r.get("host")
    cpu, gpu = r.get("cpu_ms", {}), r.get("gpu_ms", {})
    notes = " ".join(r.get("notes", []))
    m = re.search(r"in (\d+) chunks of (\d+) (?:cells|tets)", notes)
    b = re.search(r"in (\d+) buffers?", notes)
    split = (f"{m.group(1)} × {int(m.group(2)):,}" if m else "1") + (f", {b.group(1)} buffers" if b else ", 1 buffer")
    by_address = "by address" if "device addresses" in notes else ""
    dev, mesh, peak = r["device_bytes"], r["mesh_bytes"], r.get("peak_rss_bytes") or 0
    bound = mesh + 1.5 * dev
    sort = cpu.get("sort", 0) + gpu.get("sort", 0)
    rows.append(
        f"| {name} | {r['tets']:,} | {run['wall_s']:.0f} | {cpu.get('load', 0) / 1e3:.1f} | "
        f"{(cpu.get('layout', 0) + cpu.get('first_touch', 0)) / 1e3:.1f} | {gpu.get('upload', 0) / 1e3:.1f} | {sort / 1e3:.1f} | "
        f"{gpu.get('draw', 0) / 1e3:.1f} | {split}{' ' + by_address if by_address else ''} | "
        f"{dev / GB:.2f} | {mesh / GB:.2f} | {peak / GB:.2f} | {'yes' if peak <= bound else 'NO'} ({bound / GB:.1f}) |"
    )
if host:
    print(f"cube:{n}, 64², lavapipe; host: {host['cpu']} ({host.get('cpu_id', '')}), {host['cores']} cores, "
          f"{host['memory_bytes'] / 2**30:.0f} GiB, kernel {host['kernel']}")
    print()
print("| run | tets | wall s | load s | layout s | upload s | sort s | draw s | chunks, buffers | device GB | mesh GB | peak GB | peak ≤ mesh + 1.5 × device (GB) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
print("\n".join(rows))
