#!/usr/bin/env python3
"""Turns acquisition_bench's acquisition.json into the "acquisition" section of docs/benchmarks.md
(between <!-- acquisition:begin --> and <!-- acquisition:end -->) and three PNG plots:
docs/benchmarks-mls.png, docs/benchmarks-icp.png, docs/benchmarks-colour.png.
Usage: acquisition_report.py acquisition.json docs/benchmarks.md DOCS_DIR"""
import json
import os
import sys


def f(x, digits=2):
    return f"{x:.{digits}f}"


def machine(m):
    s = f"{m.get('cpu', 'unknown CPU')}, {m.get('cores', '?')} cores"
    if "memory_gib" in m:
        s += f", {m['memory_gib']:.0f} GiB RAM"
    if "kernel" in m:
        s += f", {m['kernel']}"
    return s


def failed(r):
    return f"failed: {r['error']}" if "error" in r else None


def mls_table(d, lines):
    h = d["mls_h_m"]
    lines.append("| smoothing | support radius | degree | distance to the true surface: RMS | median | "
                 "RMS on the curved objects | distance to the sample's true position (RMS) | mean neighbours | "
                 "unsmoothed | wall (median) | points/s (wall) | points per CPU-s |")
    lines.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in d["mls"]:
        if r["method"] == "none":
            lines.append(f"| none (bias-free raw points) | - | - | {f(r['surface_rms_mm'])} mm | "
                         f"{f(r['surface_median_mm'])} mm | {f(r['curved_rms_mm'])} mm | {f(r['position_rms_mm'])} mm | - | - | - | - | - |")
            continue
        rad = f"{r['support_h']:g}h = {r['support_m'] * 100:.1f} cm"
        bad = failed(r)
        if bad:
            lines.append(f"| MLS | {rad} | {r['degree']} | {bad} | | | | | | | | |")
            continue
        st = r["status"]
        lines.append(f"| MLS | {rad} | {r['degree']} | {f(r['surface_rms_mm'])} mm | {f(r['surface_median_mm'])} mm | "
                     f"{f(r['curved_rms_mm'])} mm | {f(r['position_rms_mm'])} mm | {r['mean_neighbours']:.1f} | "
                     f"{st['unsmoothed'] + st['invalid']:,} | {f(r['seconds'])} s | {r['points_per_s']:,.0f} | "
                     f"{r['points_per_cpu_s']:,.0f} |")
    del h


def icp_table(d, lines):
    rows = d["icp"]
    its = sorted({r["iterations"] for r in rows})
    keys = []
    for r in rows:
        k = (r["variant"], r["source_points"], r.get("all_points", False))
        if k not in keys:
            keys.append(k)
    by = {(r["variant"], r["source_points"], r.get("all_points", False), r["iterations"]): r for r in rows}
    lines.append("| ICP | source points | " + " | ".join(f"{i} it." for i in its) + " |")
    lines.append("|---|---:|" + "---:|" * len(its))
    for k in keys:
        cells = []
        for i in its:
            r = by.get(k + (i,))
            if r is None:
                cells.append("-")
            elif "error" in r:
                cells.append(failed(r))
            else:
                cells.append(f"{r['rotation_deg']:.3f}° / {r['translation_mm']:.1f} mm / {r['seconds']:.2f} s")
        pts = f"{k[1]:,}" + (" (all)" if k[2] else "")
        lines.append(f"| {k[0]} | {pts} | " + " | ".join(cells) + " |")


def global_table(d, lines):
    names = [s["name"] for s in d.get("global_start", [])]
    start = ", ".join(f"{s['name']} {s['rotation_deg']:.2f}° / {s['translation_mm']:.0f} mm" for s in d.get("global_start", []))
    lines.append(f"Start: {start}.")
    lines.append("")
    lines.append("| samples per scan | " + " | ".join(f"{n} (rotation / translation)" for n in names) +
                 " | distances (rounds) | match + solve steps | wall (median) | CPU |")
    lines.append("|---:|" + "---:|" * len(names) + "---:|---:|---:|---:|")
    for r in d["global"]:
        bad = failed(r)
        if bad:
            lines.append(f"| {r['source_points']:,} | {bad} |" + " |" * (len(names) + 3))
            continue
        cells = [f"{s['rotation_deg']:.4f}° / {s['translation_mm']:.2f} mm" for s in r["scans"]]
        lines.append(f"| {r['source_points']:,} | " + " | ".join(cells) +
                     f" | {r['rounds']} | {r['steps']} | {f(r['seconds'])} s | {f(r['cpu_seconds'])} s |")


def colour_table(d, lines):
    lines.append("| photos | which | coloured | median error | mean error | median without mixed pixels | "
                 "within 10 levels | seen by 2+ of them: points, median blended / one photo | wall (median) | CPU |")
    lines.append("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in d["colour"]:
        which = " + ".join(r["names"])
        bad = failed(r)
        if bad:
            lines.append(f"| {r['photos']} | {which} | {bad} | | | | | | | |")
            continue
        if "overlap_points" in r:
            ov = (f"{r['overlap_points']:,}: {f(r['overlap_median_error'])} / {f(r['overlap_median_error_single'])}"
                  if r["overlap_points"] else "0")
        else:
            ov = "-"
        lines.append(f"| {r['photos']} | {which} | {100 * r['coloured_fraction']:.1f}% ({r['coloured']:,}) | "
                     f"{f(r['median_error'])} | {f(r['mean_error'])} | {f(r['median_error_without_mixed'])} | "
                     f"{100 * r['fraction_within_10']:.1f}% | {ov} | {r['seconds']:.3f} s | {r['cpu_seconds']:.3f} s |")


def first_cap_at_final(rows):
    """Smallest iteration cap whose errors are those of the largest cap (within 2% or 0.001 deg, 0.05 mm)."""
    rows = sorted(rows, key=lambda r: r["iterations"])
    last = rows[-1]
    for r in rows:
        if (abs(r["rotation_deg"] - last["rotation_deg"]) <= max(0.02 * last["rotation_deg"], 0.001) and
                abs(r["translation_mm"] - last["translation_mm"]) <= max(0.02 * last["translation_mm"], 0.05)):
            return r
    return last


def notes(d):
    out = []
    mls = [r for r in d["mls"] if r["method"] == "mls" and "error" not in r]
    none = [r for r in d["mls"] if r["method"] == "none"]
    if mls and none:
        best = min(mls, key=lambda r: r["surface_rms_mm"])
        out.append(f"- MLS: the lowest error is degree {best['degree']} at {best['support_h']:g}h, "
                   f"{f(best['surface_rms_mm'])} mm RMS to the surface against {f(none[0]['surface_rms_mm'])} mm "
                   f"without MLS, at {best['points_per_s']:,.0f} points/s.")
        dflt = [r for r in mls if r["support_h"] == 3 and r["degree"] == 2]
        if dflt:
            out.append(f"  The pipeline's default (3h, degree 2): {f(dflt[0]['surface_rms_mm'])} mm at "
                       f"{dflt[0]['points_per_s']:,.0f} points/s.")
        by = {(r["support_h"], r["degree"]): r for r in mls}
        pairs = [(by[(h, 1)], by[(h, 2)]) for h in sorted({r["support_h"] for r in mls}) if (h, 1) in by and (h, 2) in by]
        if pairs:
            worse = all(b["surface_rms_mm"] > a["surface_rms_mm"] for a, b in pairs)
            better = all(b["surface_rms_mm"] < a["surface_rms_mm"] for a, b in pairs)
            a, b = pairs[len(pairs) // 2]
            word = "worse than" if worse else ("better than" if better else "mixed against")
            out.append(f"  Degree 2 is {word} degree 1 at every radius here ({f(b['surface_rms_mm'])} against "
                       f"{f(a['surface_rms_mm'])} mm at {a['support_h']:g}h; on the curved objects, "
                       f"{b.get('curved_evaluated', 0):,} points, {f(b['curved_rms_mm'])} against {f(a['curved_rms_mm'])} mm).")
            out.append("  Degree 1 lands where degree 0 does, because its constant term is the")
            out.append("  offset of a weighted least-squares plane from the weighted PCA plane through the same centroid:")
            out.append("  it changes the normal, not the point. Past 3h the Gaussian weights are below exp(-9), so")
            out.append("  a larger support adds neighbours and time, not accuracy.")
    icp = [r for r in d["icp"] if "error" not in r]
    for var in ["point-to-plane", "point-to-point"]:
        rows = [r for r in icp if r["variant"] == var and r.get("all_points")]
        if len(rows) >= 2:
            r = first_cap_at_final(rows)
            last = max(rows, key=lambda x: x["iterations"])
            out.append(f"- ICP {var}, all points: the error of the {last['iterations']}-iteration cap "
                       f"({last['rotation_deg']:.3f} degrees, {last['translation_mm']:.1f} mm) is reached by "
                       f"{r['iterations']} iterations, {f(r['seconds'])} s.")
    g = [r for r in d.get("global", []) if "error" not in r]
    if g:
        out.append(f"- Multiview ICP: {min(r['translation_mm'] for r in g):.2f}-{max(r['translation_mm'] for r in g):.2f} mm and "
                   f"{min(r['rotation_deg'] for r in g):.3f}-{max(r['rotation_deg'] for r in g):.3f} degrees (worst scan) "
                   f"over {g[0]['source_points']:,} to {g[-1]['source_points']:,} samples per scan, "
                   f"{f(min(r['seconds'] for r in g))}-{f(max(r['seconds'] for r in g))} s.")
    col = [r for r in d["colour"] if "error" not in r]
    if col:
        n1 = [r for r in col if r["photos"] == 1]
        nall = max(col, key=lambda r: r["photos"])
        sp = d.get("colour_spacing", {}).get("seconds")
        out.append(f"- Colour: {min(r['seconds'] for r in col):.3f}-{max(r['seconds'] for r in col):.3f} s for any number of "
                   "photos" + (f", of which {sp:.3f} s is the point spacing (a kd-tree and the k nearest neighbours of "
                               "every point, once per run)" if sp is not None else "") + ". More")
        text = (f"  photos colour more points ({100 * max(r['coloured_fraction'] for r in n1):.1f}% at most with one, "
                f"{100 * nall['coloured_fraction']:.1f}% with {nall['photos']})")
        if nall.get("overlap_points"):
            text += (f"; they overlap on few points ({nall['overlap_points']:,} seen by two or more), where the blend's "
                     f"median error is {f(nall['overlap_median_error'])} against {f(nall['overlap_median_error_single'])} "
                     "for the photos alone.")
        else:
            text += "."
        out.append(text)
    return out


def plots(d, docs):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # MLS: error and throughput against the support radius, one line per degree.
    mls = [r for r in d["mls"] if r["method"] == "mls" and "error" not in r]
    none = [r for r in d["mls"] if r["method"] == "none"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.8))
    for deg in sorted({r["degree"] for r in mls}):
        rs = sorted([r for r in mls if r["degree"] == deg], key=lambda r: r["support_h"])
        xs = [r["support_h"] for r in rs]
        line, = ax[0].plot(xs, [r["surface_rms_mm"] for r in rs], "o-", label=f"degree {deg}")
        ax[0].plot(xs, [r["curved_rms_mm"] for r in rs], "s:", color=line.get_color(), ms=4,
                   label=f"degree {deg}, curved objects")
        ax[1].plot(xs, [r["points_per_s"] / 1e3 for r in rs], "o-", label=f"degree {deg}")
    if none:
        ax[0].axhline(none[0]["surface_rms_mm"], color="gray", ls="--", label="no MLS")
    ax[0].axhline(d["scene"]["accuracy_m"] * 1e3, color="gray", ls=":", label="range noise sigma")
    radii = sorted({r["support_h"] for r in mls})
    for a in ax:
        a.set_xticks(radii)
        a.set_xticklabels([f"{x:g}h" for x in radii])
    ax[0].set_xlabel("support radius (multiples of h = 4a)")
    ax[0].set_ylabel("RMS distance to the true surface (mm)")
    ax[0].set_ylim(bottom=0)
    ax[0].legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.16))
    ax[1].set_xlabel("support radius (multiples of h = 4a)")
    ax[1].set_ylabel("thousand points/s (wall)")
    ax[1].set_ylim(bottom=0)
    ax[1].legend(fontsize=8)
    fig.suptitle("MLS denoising: accuracy against time", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(docs, "benchmarks-mls.png"), dpi=100)
    plt.close(fig)

    # ICP: errors and time against the iteration cap, one line per variant and subsample size.
    icp = [r for r in d["icp"] if "error" not in r]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    keys = []
    for r in icp:
        k = (r["variant"], r["source_points"])
        if k not in keys:
            keys.append(k)
    for k in keys:
        rs = sorted([r for r in icp if (r["variant"], r["source_points"]) == k], key=lambda r: r["iterations"])
        xs = [r["iterations"] for r in rs]
        ls = "-" if k[0] == "point-to-point" else "--"
        lab = f"{'p2p' if k[0] == 'point-to-point' else 'p2plane'} {k[1]:,} pts"
        ax[0].plot(xs, [max(r["rotation_deg"], 1e-5) for r in rs], "o" + ls, ms=3, label=lab)
        ax[1].plot(xs, [max(r["translation_mm"], 1e-3) for r in rs], "o" + ls, ms=3, label=lab)
        ax[2].plot(xs, [r["seconds"] for r in rs], "o" + ls, ms=3, label=lab)
    st = d.get("icp_start", {})
    if st:
        ax[0].axhline(st["rotation_deg"], color="gray", ls=":", label="start")
        ax[1].axhline(st["translation_mm"], color="gray", ls=":", label="start")
    for a, yl in zip(ax, ["rotation error (degrees)", "translation error at the centroid (mm)", "seconds (wall, median)"]):
        a.set_xscale("log")
        a.set_yscale("log")
        a.set_xlabel("ICP iteration cap")
        a.set_ylabel(yl)
    ax[2].legend(fontsize=7)
    fig.suptitle(f"ICP {st.get('moving', '')} onto {st.get('fixed', '')} from a perturbed start", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(docs, "benchmarks-icp.png"), dpi=100)
    plt.close(fig)

    # Colour: error, coverage and time against the number of photos (every subset a point).
    col = [r for r in d["colour"] if "error" not in r]
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6))
    counts = sorted({r["photos"] for r in col})
    for key, lab, mk in [("median_error", "median", "o"), ("mean_error", "mean", "s")]:
        ax[0].scatter([r["photos"] for r in col], [r[key] for r in col], marker=mk, label=f"{lab} (each subset)")
        ax[0].plot(counts, [sum(r[key] for r in col if r["photos"] == c) / max(1, sum(1 for r in col if r["photos"] == c))
                            for c in counts], "-", color="gray")
    ax[0].set_ylabel("colour error (0-255)")
    ax[0].legend(fontsize=8)
    ax[0].set_ylim(bottom=0)
    ax[1].scatter([r["photos"] for r in col], [100 * r["coloured_fraction"] for r in col])
    ax[1].set_ylabel("points coloured (%)")
    ax[1].set_ylim(0, 100)
    ax[2].scatter([r["photos"] for r in col], [r["seconds"] for r in col])
    ax[2].set_ylabel("seconds (wall, median)")
    ax[2].set_ylim(bottom=0)
    for a in ax:
        a.set_xlabel("photos")
        a.set_xticks(counts)
    fig.suptitle("Photo colouring: accuracy and coverage against time", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(docs, "benchmarks-colour.png"), dpi=100)
    plt.close(fig)


def main(json_path, md_path, docs):
    d = json.load(open(json_path))
    sc = d["scene"]
    lines = []
    lines.append(f"Measured {d['date'][:10]} on {machine(d['machine'])}, by `deploy/bench.sh`")
    loads = [r["load"] for k in ("mls", "icp", "global", "colour") for r in d.get(k, []) if "load" in r]
    loads += [d["load_start"], d["load_end"]]
    lines.append(f"(tests/bench/acquisition_bench.sh runs `acquisition_bench`). The machine's cores were shared with")
    lines.append(f"other builds: 1-minute load average {min(loads):.1f} to {max(loads):.1f} during the run, so wall times are")
    lines.append("upper bounds; the CPU columns are the process CPU time (all threads). Every time is the median of")
    lines.append(f"{d['reps']} runs with {d['threads']} threads and covers the whole library call (its kd-trees included).")
    lines.append("")
    lines.append(f"Input: the office scene ({sc['file']}) simulated in-process at {sc['step_deg']:g} degree steps instead of")
    lines.append(f"0.75 ({sc['points']:,} points from {len(sc['stations'])} stations, {sc['photos']} photos), effects "
                 f"{', '.join(sc['effects'])}.")
    lines.append("Its intensity bias is left out (bias-correct removes it before MLS in the pipeline), so each table")
    lines.append("measures one step. Errors are against the simulator's ground truth.")
    lines.append("")
    lines.append("### MLS denoising: support radius and degree")
    lines.append("")
    lines.append(f"h = 4a = {d['mls_h_m'] * 100:.2f} cm (a = {sc['accuracy_m'] * 1e3:.1f} mm); each station projected on its own with")
    lines.append("its scanner as the viewpoint. Distance to the true surface: unsigned distance of each output point to")
    lines.append("the object its sample hit; mixed pixels (no true surface) excluded. The second error column compares")
    lines.append("with the sample's true position on its ray, which MLS also moves the point away from sideways.")
    curved = d["mls"][0].get("curved_evaluated", 0)
    lines.append(f"Curved objects: the scene's spheres and cylinders (in the office the globe, r = 18 cm, and the bin,")
    lines.append(f"r = 16 cm), {curved:,} of the evaluated points.")
    lines.append("Unsmoothed: too few neighbours or a degenerate neighbourhood (point kept).")
    lines.append("")
    mls_table(d, lines)
    lines.append("")
    lines.append("![MLS accuracy and throughput](benchmarks-mls.png)")
    lines.append("")
    lines.append("### ICP: iterations and subsampling")
    lines.append("")
    st = d["icp_start"]
    lines.append(f"PCL ICP (`IcpAlign`) of {st['moving']} ({st['moving_points']:,} MLS points, its scanner frame) onto "
                 f"{st['fixed']} ({st['fixed_points']:,} points,")
    lines.append(f"world frame), maximum correspondence distance {st['max_distance_m'] * 100:.0f} cm, from the e2e test's "
                 f"perturbed start ({st['rotation_deg']:.2f} degrees,")
    lines.append(f"{st['translation_mm']:.1f} mm at the scan centroid). The source is every k-th point (`Subsample`); "
                 "ICP stops earlier when the")
    lines.append("transform changes by less than 1e-8. The time includes PCL's kd-tree of the target and, point-to-plane,")
    lines.append("its normals. Each cell: rotation error / translation error at the moving scan's centroid / wall seconds.")
    lines.append("")
    icp_table(d, lines)
    lines.append("")
    lines.append("The multiview ICP of rtpi-register (`RegisterGlobal`, all three scans, the same starts for the other")
    lines.append(f"two stations, {st['max_distance_m'] * 100:.0f} cm halving over at least 4 rounds, as in the e2e test), by "
                 "sample points per scan:")
    lines.append("")
    global_table(d, lines)
    lines.append("")
    lines.append("![ICP error and time](benchmarks-icp.png)")
    lines.append("")
    lines.append("### Photo colouring: number of photos")
    lines.append("")
    lines.append(f"`ColorizePoints` on the MLS points of all stations at their true poses ({d['colour_points']:,} points, "
                 "MLS normals),")
    lines.append("with the simulated photos (lens distortion and vignetting as the scene lists) and their true intrinsics")
    lines.append("and poses, every subset of the photos. Error per point: mean of |dR|, |dG|, |dB| against the true")
    lines.append("surface colour (0-255), over the coloured points. Where two or more of a subset's photos see a point,")
    lines.append("the blended colour's median error there is set against the photos' own errors on those points (the")
    lines.append("mean over the photos that see each point, then the median).")
    lines.append("")
    colour_table(d, lines)
    lines.append("")
    lines.append("![colour error, coverage and time](benchmarks-colour.png)")
    n = notes(d)
    if n:
        lines.append("")
        lines.append("Notes:")
        lines.append("")
        lines.extend(n)
    section = "\n".join(lines)

    text = open(md_path).read() if os.path.exists(md_path) else "# Benchmarks\n\nRegenerated by `deploy/bench.sh`.\n"
    begin, end = "<!-- acquisition:begin -->", "<!-- acquisition:end -->"
    block = f"{begin}\n{section}\n{end}"
    if begin in text and end in text:
        text = text[: text.index(begin)] + block + text[text.index(end) + len(end):]
    else:
        text = text.rstrip() + "\n\n## acquisition (MLS, ICP, colour)\n\n" + block + "\n"
    open(md_path, "w").write(text)
    try:
        plots(d, docs)
    except Exception as e:  # the tables are the result; the plots are a convenience
        print(f"acquisition_report: no plots: {e}", file=sys.stderr)


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:4])
