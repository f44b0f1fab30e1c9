#!/usr/bin/env python3
"""Plots the visibility benchmark (tests/bench/viewer_bench --json): correct-pixel fraction
against frame time for the exact render, PLP at each budget and cPLP (both methods), one panel
per scene, one colour per backend. Usage: viewer_report.py OUT.png RESULT.json [RESULT.json ...]"""
import json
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


if __name__ == "__main__":
    if len(sys.argv) < 3:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2:])
