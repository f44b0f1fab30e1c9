#!/usr/bin/python3
"""Contact sheet and frame-time plot for a wall run.

usage: wall_report.py FRAMES_DIR STATS_JSON OUT_DIR

FRAMES_DIR holds the stitched wall frames (frame_*.png); STATS_JSON is the client's statistics file
(a JSON object with a "frames" list of per-frame records; see docs/tools/pw-client.md). Writes
OUT_DIR/contact_sheet.png and OUT_DIR/frame_time.png.
"""
import glob
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def contact_sheet(frames, out_path, columns=4):
    if not frames:
        raise SystemExit(f"wall_report: no frames to put on a contact sheet")
    picks = frames if len(frames) <= 16 else [frames[round(i * (len(frames) - 1) / 15)] for i in range(16)]
    rows = (len(picks) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(4 * columns, 3.2 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, path in zip(axes.flat, picks):
        ax.imshow(plt.imread(path))
        ax.set_title(os.path.basename(path), fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=80)
    plt.close(fig)


def frame_time_plot(stats, out_path):
    # A view the wall did not answer (the client sends it again) has no times: left out.
    frames = [f for f in stats.get("frames", []) if f.get("answered", True)]
    if not frames:
        raise SystemExit("wall_report: statistics hold no answered frames")
    keys = [k for k in ("wall_ms", "slowest_tile_ms", "latency_ms") if all(k in f for f in frames)]
    fig, ax = plt.subplots(figsize=(8, 4))
    for k in keys:
        ax.plot([f.get("seq", i) for i, f in enumerate(frames)], [f[k] for f in frames], label=k)
    ax.set_xlabel("frame")
    ax.set_ylabel("milliseconds")
    ax.set_title("display wall frame time")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_path, dpi=100)
    plt.close(fig)


def main():
    if len(sys.argv) != 4 or sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        raise SystemExit(0 if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help") else 2)
    frames_dir, stats_path, out_dir = sys.argv[1:]
    frames = sorted(glob.glob(os.path.join(frames_dir, "*.png")))
    with open(stats_path) as f:
        stats = json.load(f)
    os.makedirs(out_dir, exist_ok=True)
    contact_sheet(frames, os.path.join(out_dir, "contact_sheet.png"))
    frame_time_plot(stats, os.path.join(out_dir, "frame_time.png"))


if __name__ == "__main__":
    main()
