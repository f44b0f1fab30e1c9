#!/usr/bin/env python3
"""Plots the visibility benchmark (tests/bench/viewer_bench --json): correct-pixel fraction
against frame time for the exact render, PLP at each budget and cPLP (both methods), one panel
per scene, one colour per backend. Usage: viewer_report.py OUT.png RESULT.json [RESULT.json ...]

--scale (tests/bench/scale_bench.sh): viewer_report.py --scale OUT.md OUT.png [--load TEXT]
BIG.json SMALL.json [...]: the page docs/benchmarks-scale.md (machine, date, load, the medians of
every run, the targets against the exact frame of the same run) and a plot of surface and ID
accuracy against frame time, one panel per run, the first run (the big model) first."""
import datetime
import json
import os
import platform
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(out, paths):
    runs = [json.load(open(p)) for p in paths]
    scenes = sorted({r["scene"] for r in runs})
    fig, axes = plt.subplots(1, len(scenes), figsize=(6.5 * len(scenes), 4.8), squeeze=False)
    markers = {"frustum": "s", "plp": "o", "cplp": "^"}
    for ax, scene in zip(axes[0], scenes):
        for k, r in enumerate(x for x in runs if x["scene"] == scene):
            colour = f"C{k}"
            plp = [row for row in r["rows"] if row["visibility"] == "plp"]
            ax.plot([row["frame_ms_median"] for row in plp], [row["accuracy_median"] for row in plp],
                    "-", color=colour, alpha=0.5)
            for row in r["rows"]:
                m = markers[row["visibility"]]
                filled = row["visibility"] != "cplp" or row["cplp_method"] == "queries"
                ax.plot(row["frame_ms_median"], row["accuracy_median"], m, color=colour,
                        markerfacecolor=colour if filled else "none", markersize=8)
                if k > 0:  # labels on the first backend only (the others repeat its modes)
                    continue
                label = "exact" if row["visibility"] == "frustum" else (
                    f'{row["visibility"]} {row["budget"] // 1000}k'
                    + ("" if row["visibility"] == "plp" else
                       (" q" if row["cplp_method"] == "queries" else " id")))
                ax.annotate(label, (row["frame_ms_median"], row["accuracy_median"]), fontsize=7,
                            xytext=(4, -12 if row["visibility"] == "cplp" else 4), rotation=30,
                            textcoords="offset points")
            ax.plot([], [], "-", color=colour, label=f'{r["backend"]} ({r["width"]}x{r["height"]})')
        ax.set_xscale("log")
        ax.set_xlabel("frame time, median over views (ms, log scale)")
        ax.set_ylabel("correct pixels (ID buffer, median)")
        ax.set_title(f"{scene} scene, {runs[0]['points']:,} points")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    fig.suptitle("What accuracy costs in time: exact (square), PLP budgets (circles), "
                 "cPLP (triangles: filled queries, open ID buffer)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


def label(row):
    if row["visibility"] == "frustum":
        return "exact"
    b = row["budget"]
    text = f"{b // 1000000}M" if b >= 1000000 and b % 1000000 == 0 else f"{b // 1000}k"
    if row["visibility"] == "plp":
        return f"plp {text}"
    return f'cplp {"q" if row["cplp_method"] == "queries" else "id"} {text}'


def machine():
    model = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} logical cores"


def scale_plot(out, runs):
    fig, axes = plt.subplots(1, len(runs), figsize=(5.6 * len(runs), 4.6), squeeze=False)
    colours = {"frustum": "C0", "plp": "C1", "cplp": "C2"}
    for ax, r in zip(axes[0], runs):
        plp = [row for row in r["rows"] if row["visibility"] == "plp"]
        ax.plot([row["frame_ms_median"] for row in plp],
                [row["accuracy_surface_median"] for row in plp], "-", color="C1", alpha=0.5)
        ax.plot([row["frame_ms_median"] for row in plp], [row["accuracy_median"] for row in plp],
                ":", color="C1", alpha=0.5)
        for row in r["rows"]:
            c = colours[row["visibility"]]
            m = {"frustum": "s", "plp": "o", "cplp": "^"}[row["visibility"]]
            ax.plot(row["frame_ms_median"], row["accuracy_surface_median"], m, color=c,
                    markersize=8)
            ax.plot(row["frame_ms_median"], row["accuracy_median"], m, color=c,
                    markerfacecolor="none", markersize=8)
            ax.annotate(label(row), (row["frame_ms_median"], row["accuracy_surface_median"]),
                        fontsize=7, xytext=(4, 4), rotation=30, textcoords="offset points")
        ax.axhline(0.95, color="grey", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.set_xlabel("frame time, median over views (ms, log scale)")
        ax.set_ylabel("accuracy (median): filled surface, open ID buffer")
        ax.set_title(f'{r["scene"]}: {r["points"]:,} points, {r["width"]}x{r["height"]}, '
                     f'{r["backend"]}', fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("Accuracy against time: exact (squares), PLP budgets (circles), cPLP (triangles)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def scale_page(out_md, out_png, load, runs):
    big, small = runs[0], runs[1]
    lines = [
        "# Benchmarks: the renderer on a model far larger than a frame",
        "",
        "Regenerated by `tests/bench/scale_bench.sh` (it builds the building stress model of",
        "[building_gen](tools/building_gen.md) with `pw-prep oct-gen --capacity 4000` unless it is",
        "already built, then runs `viewer_bench`); do not edit by hand. Medians over the views of",
        "each run; each view rendered `reps` times, the best kept; accuracies measured by the frame",
        "renderer against the exact frame of the same view (docs/architecture-viewer.md",
        '"Accuracy"). The exact frame (`frustum`) of each run is its baseline.',
        "",
        f"- machine: {machine()}",
        f"- date: {datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- load average (1, 5, 15 min) at the start of each run: "
        f"{'; '.join(load.split(';')) if load else 'not recorded'} (a shared machine: frame "
        "times vary with the load; compare rows of the same run)",
        "",
    ]
    for r in runs:
        views = f'{r["views"]} views' + (" from the camera path of building_gen --views (inside "
                                          "rooms)" if r.get("path") else " at random positions")
        lines += [f'## {r["scene"]}: {r["points"]:,} points', "",
                  f'{r["backend"]} backend, {r["width"]}x{r["height"]}, {views}, {r["reps"]} reps.',
                  "",
                  "| visibility | budget | frame ms | of exact | visibility ms | draw ms | points "
                  "drawn | nodes drawn | cPLP passes | ID accuracy | ID (foreground) | surface "
                  "accuracy | surface (foreground) | colour PSNR dB |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        exact = r["rows"][0]["frame_ms_median"]
        for row in r["rows"]:
            budget = "-" if row["visibility"] == "frustum" else f'{row["budget"]:,}'
            name = row["mode"]
            lines.append(
                f'| {name} | {budget} | {row["frame_ms_median"]:.1f} | '
                f'{100 * row["frame_ms_median"] / exact:.0f}% | '
                f'{row.get("visibility_ms_median", 0):.1f} | {row.get("draw_ms_median", 0):.1f} | '
                f'{row["points_drawn_median"]:,.0f} | {row["nodes_drawn_median"]:.0f} | '
                f'{row["cplp_passes_median"]:.0f} | {row["accuracy_median"]:.4f} | '
                f'{row["accuracy_foreground_median"]:.4f} | {row["accuracy_surface_median"]:.4f} | '
                f'{row["accuracy_surface_foreground_median"]:.4f} | {row["color_psnr_median"]:.1f} |')
        lines.append("")
    # The targets, from the big model's run and the first small one.
    ex = big["rows"][0]["frame_ms_median"]
    plp = [row for row in big["rows"] if row["visibility"] == "plp"]
    good = [row for row in plp if row["accuracy_surface_median"] >= 0.95]
    lines += ["## Targets", "", "| target | measured | met |", "|---|---|---|"]
    if good:
        g = min(good, key=lambda row: row["frame_ms_median"])
        ratio = g["frame_ms_median"] / ex
        lines.append(f'| PLP >= 95% surface accuracy at <= 20% of the exact time ({big["scene"]}) | '
                     f'{label(g)}: {g["accuracy_surface_median"]:.4f} at {g["frame_ms_median"]:.1f}'
                     f' ms = {100 * ratio:.1f}% of {ex:.1f} ms | {"yes" if ratio <= 0.2 else "no"} |')
    else:
        lines.append(f'| PLP >= 95% surface accuracy at <= 20% of the exact time | no budget reaches '
                     f'95% | no |')
    for row in big["rows"]:
        if row["visibility"] != "cplp":
            continue
        ratio = row["frame_ms_median"] / ex
        ok = row["accuracy_median"] >= 1.0 and ratio <= 0.5
        lines.append(f'| cPLP ID accuracy 1.0 at <= 50% of the exact time ({label(row)}, '
                     f'{big["scene"]}) | {row["accuracy_median"]:.4f} at '
                     f'{row["frame_ms_median"]:.1f} ms = {100 * ratio:.1f}% | '
                     f'{"yes" if ok else "no"} |')
    srows = {(row["visibility"], row["budget"]): row for row in small["rows"]}
    for row in plp:
        o = srows.get(("plp", row["budget"]))
        # Comparable only where both frames drew (nearly) the whole budget.
        if not o or o["points_drawn_median"] < 0.9 * row["budget"] or \
                row["points_drawn_median"] < 0.9 * row["budget"]:
            continue
        ratio = row["frame_ms_median"] / o["frame_ms_median"]
        vratio = row.get("visibility_ms_median", 0) / max(o.get("visibility_ms_median", 0), 1e-9)
        lines.append(f'| PLP at a fixed budget <= 1.5x per frame on {big["scene"]} against '
                     f'{small["scene"]} ({label(row)}) | {row["frame_ms_median"]:.1f} / '
                     f'{o["frame_ms_median"]:.1f} ms = {ratio:.2f}x (visibility '
                     f'{row.get("visibility_ms_median", 0):.1f} / '
                     f'{o.get("visibility_ms_median", 0):.1f} ms = {vratio:.2f}x) | '
                     f'{"yes" if ratio <= 1.5 else "no"} |')
    lines += ["", f"![accuracy against frame time]({os.path.basename(out_png)})", ""]
    with open(out_md, "w") as f:
        f.write("\n".join(lines))
    scale_plot(out_png, runs)
    print(f"wrote {out_md} and {out_png}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--scale":
        args = sys.argv[2:]
        load = ""
        if len(args) > 2 and args[2] == "--load":
            load = args[3]
            args = args[:2] + args[4:]
        if len(args) < 4:
            print(__doc__)
            sys.exit(2)
        scale_page(args[0], args[1], load, [json.load(open(p)) for p in args[2:]])
        sys.exit(0)
    if len(sys.argv) < 3:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2:])
