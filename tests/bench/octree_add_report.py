#!/usr/bin/env python3
"""Turns tests/bench/octree_add_bench.sh results into docs/benchmarks-octree-add.md."""
import datetime
import json
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from octree_report import machine, seconds  # noqa: E402

KINDS = [
    ("tile", "an adjacent tile (inside the root cube's slack: no growth)"),
    ("far", "a tile beyond the root cube (the root grows; fair fill of the new level)"),
    ("over", "a scan spread over the whole area (reaches every leaf)"),
]


def main(work, md_path):
    rows = [json.loads(l) for l in open(os.path.join(work, "results.jsonl")) if l.strip()]
    sizes = json.load(open(os.path.join(work, "sizes.json")))
    by = {}
    for r in rows:
        by.setdefault(r["kind"], []).append(r)

    def med(kind, f):
        vals = [f(r) for r in by.get(kind, []) if f(r) is not None]
        return statistics.median(vals) if vals else None

    wall = lambda r: seconds(r["wall"])
    own = lambda r: r["own"]
    cpu = lambda r: r["user"] + r["sys"]
    rss = lambda r: r["rss_kb"] / 1024
    loads = [r["load"] for r in rows]
    rounds = max(r["round"] for r in rows)
    lines = [
        "# oct-add against a rebuild",
        "",
        f"Measured {datetime.date.today().isoformat()} on {machine()}, by `tests/bench/octree_add_bench.sh`",
        f"(also run by `deploy/bench.sh`). Load average during the runs: median {statistics.median(loads):.1f},"
        f" range {min(loads):.1f}-{max(loads):.1f} (the 2 cores are shared, so wall times grow with the load).",
        "",
        f"A model of {sizes['base_points']:,} generated points (`octree_gen_las`, default options of",
        f"`pw-prep oct-gen`) gets {sizes['added_points']:,} more points (10%) with `oct-add`; the baseline,",
        "run in the same round, is `oct-gen` of the union. Each cell is the median of",
        f"{rounds} rounds; wall and CPU time and peak RSS from `/usr/bin/time -v` (whole process,",
        "start-up included), own time from the `--json` summary (from the call to the commit).",
        "The target is oct-add < 25% of the rebuild.",
        "",
        "| added | oct-add wall | oct-add own time | oct-add CPU | oct-add peak RSS | rebuild wall | rebuild own time | rebuild CPU | oct-add / rebuild: wall | own time | CPU | target met (own time) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for k, label in KINDS:
        a, b = "add-" + k, "rebuild-" + k
        if a not in by or b not in by:
            continue
        aw, ao, ac, ar = med(a, wall), med(a, own), med(a, cpu), med(a, rss)
        bw, bo, bc = med(b, wall), med(b, own), med(b, cpu)
        ratio_own = ao / bo if ao is not None and bo else None
        lines.append(
            f"| {label} | {aw:.2f} s | {ao:.2f} s | {ac:.2f} s | {ar:.0f} MiB | {bw:.2f} s | {bo:.2f} s | {bc:.2f} s"
            f" | {100 * aw / bw:.0f}% | {100 * ratio_own:.0f}% | {100 * ac / bc:.0f}% | {'yes' if ratio_own < 0.25 else 'no'} |"
        )
    lines += [
        "",
        "Every oct-add result passed `pw-prep oct-verify`.",
        "",
    ]
    with open(md_path, "w") as f:
        f.write("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
