#!/usr/bin/env python3
"""Two or more render queries in turn on one running daemon: per query, the medians of the GPU
sum (Server-Timing's passes), of the HTTP wall time and of each pass-name prefix, and every
frame's sum, so a machine whose speed changes shows it (docs/benchmarks.md, issue 40).

  bench/ab/queries_in_turn.py --port 8080 --scene ID --rounds 8 --prefixes lighting,ibl. \
      'quality=balanced&ibl_fuse=1' 'quality=balanced&ibl_fuse=0'
"""
import argparse, collections, statistics, time, urllib.request

ap = argparse.ArgumentParser()
ap.add_argument("--port", type=int, default=8080)
ap.add_argument("--scene", default="", help="a stored scene's id (empty: the default scene)")
ap.add_argument("--size", default="1024x768")
ap.add_argument("--rounds", type=int, default=8, help="measured rounds, after 2 of warm-up")
ap.add_argument("--prefixes", default="", help="comma list of pass-name prefixes to sum apart")
ap.add_argument("queries", nargs="+")
a = ap.parse_args()
w, h = a.size.split("x")
prefixes = [p for p in a.prefixes.split(",") if p]
total = {q: [] for q in a.queries}
wall = {q: [] for q in a.queries}
part = {q: collections.defaultdict(list) for q in a.queries}
for r in range(a.rounds + 2):
    for q in a.queries:
        url = f"http://127.0.0.1:{a.port}/v1/render?width={w}&height={h}" + (f"&scene={a.scene}" if a.scene else "") + "&" + q
        t = time.monotonic()
        with urllib.request.urlopen(url) as res:
            res.read()
            timing = res.headers.get("Server-Timing", "")
        ms = (time.monotonic() - t) * 1000
        s, by = 0.0, collections.defaultdict(float)
        for entry in timing.split(","):
            name = entry.strip().split(";")[0]
            if "dur=" not in entry or name == "queue":
                continue
            d = float(entry.split("dur=")[1].split(";")[0])
            s += d
            for p in prefixes:
                if name.startswith(p):
                    by[p] += d
        if r >= 2:
            total[q].append(s)
            wall[q].append(ms)
            for p in prefixes:
                part[q][p].append(by[p])
for q in a.queries:
    parts = " | ".join(f"{p}* {statistics.median(part[q][p]):.1f}" for p in prefixes)
    frames = " ".join(f"{x:.0f}" for x in total[q])
    print(f"{q}: GPU sum {statistics.median(total[q]):.1f} ms, wall {statistics.median(wall[q]):.1f} ms" + (f" | {parts}" if parts else "") + f"  (each frame's sum: {frames})")
