#!/usr/bin/env python3
"""Turns tests/bench/octree_bench.sh results into the "octree" section of docs/benchmarks.md
(between <!-- octree:begin --> and <!-- octree:end -->) and a PNG plot."""
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys


def seconds(wall):
    parts = [float(p) for p in wall.split(":")]
    s = 0.0
    for p in parts:
        s = s * 60 + p
    return s


def machine():
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    return f"{cpu}, {os.cpu_count()} cores, {mem:.0f} GiB RAM, {platform.system()} {platform.release()}"


def main(work, md_path, png_path):
    runs = [json.loads(l) for l in open(os.path.join(work, "results.jsonl")) if l.strip()]
    # Repetitions of a name (rep 1, 2, ...) become one row of medians; an unnumbered run of a
    # name replaces earlier ones.
    groups = {}
    for r in runs:
        if not r.get("rep"):
            groups[r["name"]] = []
        groups.setdefault(r["name"], []).append(r)
    by = {}
    for name, rs in groups.items():
        med = lambda f: statistics.median(f(r) for r in rs)
        r = dict(rs[-1])
        r["n"] = len(rs)
        r["s"] = med(lambda x: seconds(x["wall"]))
        r["rss_kb"] = med(lambda x: x["rss_kb"])
        r["cpu"] = med(lambda x: x.get("user", 0) + x.get("sys", 0))
        r["load"] = med(lambda x: x.get("load", 0))
        owns = [x["own"] for x in rs if x.get("own")]
        r["own"] = statistics.median(owns) if owns else None
        r["load_range"] = (min(x.get("load", 0) for x in rs), max(x.get("load", 0) for x in rs))
        r["rate"] = r["points"] / r["s"] if r["s"] > 0 else 0
        r["rss_mib"] = r["rss_kb"] / 1024
        r["cpu_rate"] = r["points"] / r["cpu"] if r["cpu"] > 0 else 0
        by[name] = r
    rows = list(by.values())
    reps = max((r["n"] for r in rows if r["kind"] == "gen"), default=1)
    lines = []
    lines.append(f"Measured {datetime.date.today().isoformat()} on {machine()}, by `deploy/bench.sh`")
    lines.append("(tests/bench/octree_bench.sh). Wall time and peak RSS from `/usr/bin/time -v`, whole process")
    lines.append("(reading the LAS file included). Default options: capacity 10000, resolution 0.1 mm,")
    lines.append("memory budget 1/4 of RAM up to 1 GiB, all cores. Inputs are synthetic aerial-like LAS 1.4 files")
    lines.append("(`octree_gen_las`: 2 km x 2 km terrain with roofs, intensity, RGB) and the real autzen_trim.las.")
    lines.append("")
    lines.append("CPU time is user + system of the whole process (all threads); the load average at the end of each")
    lines.append("run is given because the machine's 2 cores are shared and wall time grows with the load.")
    if reps > 1:
        lines.append(f"Each oct-gen and `info` cell is the median of {reps} runs (the load column: median and range).")
    lines.append("")
    lines.append("The oct-gen summary's own time (`seconds` of `--json`: from the call to the commit, without the")
    lines.append("process start) is given too.")
    lines.append("")
    lines.append("| input | points | `info` (read only) wall | oct-gen wall | oct-gen points/s (wall) | oct-gen own time (points/s) | oct-gen CPU | points per CPU-s | peak RSS | load |")
    lines.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    gens = sorted([r for r in rows if r["kind"] == "gen"], key=lambda r: (r["name"].endswith("autzen"), r["points"]))

    def own(r):
        return f"{r['own']:.2f} s ({r['points'] / r['own'] / 1e6:.2f} M)" if r.get("own") else "-"

    def load(r):
        lo, hi = r["load_range"]
        return f"{r['load']:.1f}" if r["n"] < 2 else f"{r['load']:.1f} ({lo:.1f}-{hi:.1f})"

    for g in gens:
        key = g["name"][4:]
        rd = by.get("read-" + key)
        read = f"{rd['s']:.2f} s ({rd['rate']/1e6:.2f} M/s)" if rd else "-"
        label = "autzen_trim.las (real)" if key == "autzen" else f"generated LAS"
        lines.append(f"| {label} | {g['points']:,} | {read} | {g['s']:.2f} s | {g['rate']/1e6:.2f} M | {own(g)} | {g['cpu']:.2f} s | {g['cpu_rate']/1e6:.2f} M | {g['rss_mib']:.0f} MiB | {load(g)} |")
    lines.append("")
    bases = [(g, by.get("base-" + g["name"])) for g in gens]
    if any(b for _, b in bases):
        what = os.environ.get("PW_BENCH_BASELINE_NAME", "an earlier pw-prep")
        lines.append(f"Against a baseline binary (`PW_BENCH_BASELINE`: {what}), its runs interleaved with the")
        lines.append("ones above on the same files, medians likewise; speed-up = baseline / new:")
        lines.append("")
        lines.append("| input | points | baseline wall | baseline points/s | baseline own time (points/s) | baseline CPU | baseline peak RSS | speed-up (wall) | speed-up (own time) | speed-up (CPU) | RSS new / baseline | load |")
        lines.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for g, b in bases:
            if not b:
                continue
            label = "autzen_trim.las (real)" if g["name"].endswith("autzen") else "generated LAS"
            ratio = f"{b['own']/g['own']:.2f}x" if b.get("own") and g.get("own") else "-"
            lines.append(f"| {label} | {g['points']:,} | {b['s']:.2f} s | {b['rate']/1e6:.2f} M | {own(b)} | {b['cpu']:.2f} s | {b['rss_mib']:.0f} MiB | {b['s']/g['s']:.2f}x | {ratio} | {b['cpu']/max(g['cpu'],1e-9):.2f}x | {g['rss_mib']/b['rss_mib']:.2f} | {load(b)} |")
        lines.append("")
    adds = [("tile", "a new adjacent tile (outside the old bounds)"),
            ("over", "an overlapping scan spread over the whole area")]
    if any(("add-" + k) in by for k, _ in adds):
        lines.append("oct-add of 10% more points to the model of the generated base file, against oct-gen of the union")
        lines.append("(one run each):")
        lines.append("")
        lines.append("| added | points | oct-add wall | oct-add own time | oct-add CPU | peak RSS | rebuild wall | rebuild own time | rebuild CPU | oct-add / rebuild (wall, own time, CPU) |")
        lines.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for k, text in adds:
            a, rb = by.get("add-" + k), by.get("rebuild-" + k)
            if not a or not rb:
                continue
            secs = lambda r: f"{r['own']:.2f} s" if r.get("own") else "-"
            own_ratio = f"{100*a['own']/rb['own']:.0f}%" if a.get("own") and rb.get("own") else "-"
            lines.append(f"| {text} | {a['points']:,} | {a['s']:.2f} s | {secs(a)} | {a['cpu']:.2f} s | {a['rss_mib']:.0f} MiB | {rb['s']:.2f} s | {secs(rb)} | {rb['cpu']:.2f} s | {100*a['s']/rb['s']:.0f}%, {own_ratio}, {100*a['cpu']/max(rb['cpu'],1e-9):.0f}% |")
        lines.append("")
    lines.append("Notes: every run includes the start of `pw-prep`, which links PCL, VTK and OpenCV and spends about")
    lines.append("0.4 s of CPU (0.5 s wall here, 1-2 s under load) resolving shared-library symbols before main: that")
    lines.append("dominates the small inputs (see the `info` column and the own time) and is part of both sides of")
    lines.append("the oct-add / rebuild ratios. The adjacent tile lies inside the root cube's slack, so the root")
    lines.append("does not grow; the overlapping scan reaches every leaf, which are rewritten (no coarse node changes).")
    lines.append("")
    lines.append("![oct-gen throughput and memory](benchmarks-octree.png)")
    section = "\n".join(lines)

    text = open(md_path).read() if os.path.exists(md_path) else "# Benchmarks\n\nRegenerated by `deploy/bench.sh`.\n"
    begin, end = "<!-- octree:begin -->", "<!-- octree:end -->"
    block = f"{begin}\n{section}\n{end}"
    if begin in text and end in text:
        pre = text[: text.index(begin)]
        post = text[text.index(end) + len(end):]
        text = pre + block + post
    else:
        text = text.rstrip() + "\n\n## octree\n\n" + block + "\n"
    open(md_path, "w").write(text)

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        g = [r for r in gens if not r["name"].endswith("autzen")]
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
        xs = [r["points"] for r in g]
        ax[0].plot(xs, [r["rate"] / 1e6 for r in g], "o-", label="oct-gen")
        rd = [by.get("read-" + r["name"][4:]) for r in g]
        ax[0].plot(xs, [r["rate"] / 1e6 if r else 0 for r in rd], "s--", label="read only (info)")
        gb = [(r["points"], by.get("base-" + r["name"])) for r in g]
        gb = [(x, b) for x, b in gb if b]
        if gb:
            ax[0].plot([x for x, _ in gb], [b["rate"] / 1e6 for _, b in gb], "^:", label="oct-gen baseline")
            ax[1].plot([x for x, _ in gb], [b["rss_mib"] for _, b in gb], "^:", label="baseline")
        ax[0].axhline(2.0, color="gray", ls=":", label="target 2 M/s")
        ax[0].set_xscale("log"); ax[0].set_xlabel("points"); ax[0].set_ylabel("M points/s"); ax[0].legend()
        ax[1].plot(xs, [r["rss_mib"] for r in g], "o-", label="oct-gen")
        ax[1].axhline(2048, color="gray", ls=":", label="limit 2 GiB")
        ax[1].set_xscale("log"); ax[1].set_xlabel("points"); ax[1].set_ylabel("peak RSS (MiB)"); ax[1].legend()
        fig.tight_layout()
        fig.savefig(png_path, dpi=100)
    except Exception as e:  # the table is the result; the plot is a convenience
        print(f"octree_report: no plot: {e}", file=sys.stderr)


if __name__ == "__main__":
    main(*sys.argv[1:4])
