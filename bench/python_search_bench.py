#!/usr/bin/env python3
"""The Python module's cost per search against the engine's own (a benchmark, not a test; docs/python.md).

    PYTHONPATH=build/python python3 bench/python_search_bench.py DB [SKETCH.json ...] [--repeat 200]

For each sketch (default: data/sketches/*.json), in one process, on one warm searcher, in turn:
  engine     Collection::search timed in C++ (no Python in it), and parse_query + Collection::search;
  search     db.search(dict): the keywords, the dict to JSON, parse_query, the search, the result objects;
  joints     db.search(joints=(21, 2) array) of the same sketch's 2D skeleton;
  many       db.search_many of 20 copies of the dict (repeat / 20 batches), per query.
Prints the medians (ms), the binding's overhead over the engine's search alone (the median of
each db.search less the engine's search just before it, ms and % of the engine's median), and
search_many's queries per second.
"""

import argparse
import json
import os
import pathlib
import platform
import statistics
import time

import numpy as np

import sketch2mocap as s2m

ROOT = pathlib.Path(__file__).resolve().parents[1]


def median_ms(seconds):
    return 1e3 * statistics.median(seconds)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("database")
    ap.add_argument("sketches", nargs="*", default=sorted(str(p) for p in (ROOT / "data" / "sketches").glob("*.json")))
    ap.add_argument("--repeat", type=int, default=200, help="searches of each kind per sketch")
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--backend", default="auto")
    a = ap.parse_args()

    db = s2m.open(a.database)
    request = s2m._request(a.top, False, None, 0, 0.5, 0.01, 1.0)
    engine = s2m._engine(a.backend, "points", 5, 3.0, (-10, 55), 16, 0.0015, 0.02, None, False, None, 1000, 4000)
    print(f"{db!r}; {os.cpu_count()} cores ({platform.processor() or platform.machine()}), "
          f"top {a.top}, {a.repeat} searches of each kind per sketch")
    print(f"{'sketch':26} {'engine':>8} {'+parse':>8} {'search':>8} {'joints':>8} {'many':>8} {'overhead':>14} "
          f"{'many q/s':>9}")
    for path in a.sketches:
        query = json.loads(pathlib.Path(path).read_text())
        warm = db.search(query, top=a.top, backend=a.backend)  # the searcher made, the caches warm
        skeleton = warm.to_json(projections=True)["poses"][0]["sketch"]
        joints = np.full((21, 2), np.nan)
        for name, point in skeleton.items():
            joints[s2m.JOINT_NAMES.index(name)] = point
        one_pose = len(query["poses"]) == 1 and not query.get("curves")
        engine_s, parse_s, search_s, joints_s, many_s = [], [], [], [], []
        # One of each, in turn, so that drift and other processes weigh on all alike; the
        # engine's times are taken inside C++ around Collection::search (no Python in them).
        for _ in range(a.repeat):
            t = s2m._core._bench_search(db, query, request, engine, 1)
            engine_s += t["search_s"]
            parse_s += t["parse_search_s"]
            t0 = time.perf_counter()
            db.search(query, top=a.top, backend=a.backend)
            search_s.append(time.perf_counter() - t0)
            if one_pose:
                t0 = time.perf_counter()
                db.search(joints=joints, top=a.top, backend=a.backend)
                joints_s.append(time.perf_counter() - t0)
        batch = 20
        for _ in range(max(1, a.repeat // batch)):
            t0 = time.perf_counter()
            db.search_many([query] * batch, top=a.top, backend=a.backend)
            many_s.append((time.perf_counter() - t0) / batch)
        e, p, s, m = median_ms(engine_s), median_ms(parse_s), median_ms(search_s), median_ms(many_s)
        j = f"{median_ms(joints_s):8.3f}" if joints_s else f"{'-':>8}"
        # The binding's cost: the median of each db.search less the engine's search just before it
        # (pairs taken together, so that what slows the machine for a while cancels out).
        d = median_ms([b - a for a, b in zip(engine_s, search_s)])
        print(f"{pathlib.Path(path).name:26} {e:8.3f} {p:8.3f} {s:8.3f} {j} {m:8.3f} {d:6.3f} {100 * d / e:5.1f}% "
              f"{1e3 / m:9.0f}")


if __name__ == "__main__":
    main()
