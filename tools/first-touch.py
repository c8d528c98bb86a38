#!/usr/bin/env python3
"""The machine's cost of fresh memory, apart from cellproj: for each size, map that
much anonymous memory and time one request that backs every page of it
(MADV_POPULATE_WRITE, Linux 5.14 on), as the layout does with a CPU device's memory
(`cpu_ms.first_touch`, docs/results.md). On a virtual machine that hands freed memory
back to its host (free page reporting), pages past what the guest holds cost several
times more each; this shows that rate at each size, with no cellproj code involved.

  tools/first-touch.py [GB ...]        (default 0.5 2 6; each size ROUNDS=2 times)
  PAUSE=3 seconds between rounds, so memory freed by one round is handed back first
  PAGES=small (the default), huge (MADV_HUGEPAGE asked for first, as cellproj's
  arrays read at random each frame do: mem::advise_huge) or both (alternating)

Prints one Markdown table on stdout; exits 2 on a bad size or where the system
refuses the request."""
import mmap, os, sys, time

def fail(msg):
    print(f"first-touch: {msg}", file=sys.stderr)
    sys.exit(2)

MADV_POPULATE_WRITE = getattr(mmap, "MADV_POPULATE_WRITE", 23)
MADV_HUGEPAGE = getattr(mmap, "MADV_HUGEPAGE", 14)
pages = os.environ.get("PAGES", "small")
if pages not in ("small", "huge", "both"):
    fail(f"PAGES must be small, huge or both, not '{pages}'")
kinds = ["small", "huge"] if pages == "both" else [pages]
try:
    sizes = [float(a) for a in sys.argv[1:]] or [0.5, 2.0, 6.0]
    rounds, pause = int(os.environ.get("ROUNDS", "2")), float(os.environ.get("PAUSE", "3"))
except ValueError as e:
    fail(f"sizes are GB, ROUNDS a count and PAUSE seconds: {e}")
if rounds < 1 or pause < 0 or any(not (0 < s < 1024) for s in sizes):
    fail("sizes must lie in (0, 1024) GB, ROUNDS be at least 1 and PAUSE not negative")
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
print(f"fresh memory backed by one MADV_POPULATE_WRITE a round; host: {cpu}, {os.cpu_count()} cores, "
      f"kernel {os.uname().release}")
print()
print("| GB | pages | round | seconds | GB/s |")
print("|---|---|---|---|---|")
for gb in sizes:
    n = int(gb * 1e9) // mmap.PAGESIZE * mmap.PAGESIZE
    for r in range(1, rounds + 1):
        for kind in kinds:
            m = mmap.mmap(-1, n, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
            t = time.perf_counter()
            try:
                if kind == "huge":
                    m.madvise(MADV_HUGEPAGE, 0, n)
                m.madvise(MADV_POPULATE_WRITE, 0, n)
            except OSError as e:
                fail(f"the system refused to back {gb} GB in {kind} pages: {e}")
            s = time.perf_counter() - t
            m.close()
            print(f"| {gb:g} | {kind} | {r} | {s:.2f} | {n / 1e9 / s:.2f} |", flush=True)
            time.sleep(pause)
