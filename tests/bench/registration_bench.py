#!/usr/bin/env python3
"""Registration benchmark: pose error, verdict and time of `pw-prep rtpi-register` with default
options on simulated pairs (office, corridor, outdoor site) and real ones (../shared/data bunny
scans), each from a start 1 degree and a few cm (bunny: 3 mm) off the truth given with --initial,
for this build and a baseline binary in the same run. Writes a markdown table.
Usage: registration_bench.py --prep PW_PREP --baseline PW_PREP --work DIR --out FILE.md"""
import argparse, datetime, json, math, os, platform, subprocess, sys, time


def mm(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def mv(A, v):
    return [sum(A[i][k] * v[k] for k in range(3)) for i in range(3)]


def add(a, b):
    return [x + y for x, y in zip(a, b)]


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def norm(v):
    return math.sqrt(sum(x * x for x in v))


def tr(A):
    return [[A[j][i] for j in range(3)] for i in range(3)]


EYE = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]


def rot(axis, deg):
    n = norm(axis)
    a = [x / n for x in axis]
    t = math.radians(deg)
    K = [[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]
    K2 = mm(K, K)
    return [[EYE[i][j] + math.sin(t) * K[i][j] + (1 - math.cos(t)) * K2[i][j] for j in range(3)]
            for i in range(3)]


def quat_from_R(R):
    w = math.sqrt(max(0, 1 + R[0][0] + R[1][1] + R[2][2])) / 2
    x = math.copysign(math.sqrt(max(0, 1 + R[0][0] - R[1][1] - R[2][2])) / 2, R[2][1] - R[1][2])
    y = math.copysign(math.sqrt(max(0, 1 - R[0][0] + R[1][1] - R[2][2])) / 2, R[0][2] - R[2][0])
    z = math.copysign(math.sqrt(max(0, 1 - R[0][0] - R[1][1] + R[2][2])) / 2, R[1][0] - R[0][1])
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return [w / n, x / n, y / n, z / n]


def R_from_quat(q):
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def write_tf(path, poses):
    with open(path, "w") as f:
        f.write("pw-transforms 1\n")
        for name, (R, t) in poses.items():
            f.write("scan %s %s\n" % (name, " ".join("%.17g" % v for v in quat_from_R(R) + list(t))))


def read_tf(path):
    d = {}
    for line in open(path):
        s = line.split()
        if s and s[0] == "scan":
            v = list(map(float, s[2:]))
            d[s[1]] = (R_from_quat(v[:4]), v[4:])
    return d


def run_pair(prep, fixed, moving, truth, centre, start, work):
    """One rtpi-register run; returns (deg, m, verdict, seconds, exit code)."""
    Rt, tt = truth
    dR, dt = start
    R0 = mm(dR, Rt)
    t0 = add(add(mv(dR, sub(tt, centre)), centre), dt)
    tfp = os.path.join(work, "start.transforms")
    out = os.path.join(work, "result.transforms")
    if os.path.exists(out):
        os.remove(out)
    write_tf(tfp, {os.path.basename(fixed): (EYE, [0, 0, 0]), os.path.basename(moving): (R0, t0)})
    args = [prep, "rtpi-register", fixed, moving, "--initial", tfp, "-o", out, "--json"]
    t1 = time.monotonic()
    r = subprocess.run(args, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
    sec = time.monotonic() - t1
    if not os.path.exists(out):
        return None, None, "error", sec, r.returncode
    Rr, trr = read_tf(out)[os.path.basename(moving)]
    M = mm(Rr, tr(Rt))
    deg = math.degrees(math.acos(max(-1, min(1, (M[0][0] + M[1][1] + M[2][2] - 1) / 2))))
    err = norm(sub(add(mv(Rr, sub(centre, tt)), trr), add(mv(Rt, sub(centre, tt)), tt)))
    verdict = "-"
    try:
        js = json.loads(r.stdout)
        verdict = js.get("verdict", "-")
    except ValueError:
        pass
    return deg, err, verdict, sec, r.returncode


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--prep", required=True)
    ap.add_argument("--baseline", required=True)
    ap.add_argument("--baseline-label", default="main")
    ap.add_argument("--work", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--data", default="../shared/data")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    sim = os.path.join(a.work, "sim")
    pairs = []  # (label, fixed, moving, truth, centre, start)
    good = (rot([0.3, 0.2, 1], 1.0), [0.03, -0.03, 0.01])
    for scene in ["office", "corridor", "utm-site"]:
        d = os.path.join(sim, scene)
        subprocess.run([a.prep, "simulate", "config/scenes/%s.toml" % scene, "-o", d, "--no-photos"],
                       check=True, capture_output=True)
        gt = json.load(open(os.path.join(d, "ground-truth.json")))
        st = gt["stations"]
        for i in range(len(st) - 1):
            f = os.path.join(d, st[i]["name"] + ".rtpi")
            m = os.path.join(d, st[i + 1]["name"] + ".rtpi")
            # rtpi points are read in the world frame: the truth is the identity; rotate about
            # the moving station.
            pairs.append(("%s %s -> %s" % (scene, st[i + 1]["name"], st[i]["name"]), f, m,
                          (EYE, [0, 0, 0]), st[i + 1]["pose"]["position"], good))
    bunny = os.path.join(a.data, "bunny-scans")
    if os.path.isdir(bunny):
        conf = {}
        for line in open(os.path.join(bunny, "bun.conf")):
            s = line.split()
            if s and s[0] == "bmesh":
                t = list(map(float, s[2:5]))
                q = list(map(float, s[5:9]))
                conf[s[1]] = (R_from_quat([-q[3], q[0], q[1], q[2]]), t)
        for m in ["bun045.ply", "bun315.ply", "chin.ply", "top2.ply"]:
            pairs.append(("bunny %s -> bun000.ply" % m, os.path.join(bunny, "bun000.ply"),
                          os.path.join(bunny, m), conf[m], [-0.027, 0.1, 0.0],
                          (rot([0.3, 0.2, 1], 1.0), [0.003, -0.002, 0.001])))
    else:
        print("registration_bench: %s absent, simulated pairs only" % bunny, file=sys.stderr)
    rows = []
    for k, (label, f, m, truth, centre, start) in enumerate(pairs):
        print("registration_bench: pair %d/%d %s" % (k + 1, len(pairs), label), file=sys.stderr)
        res = [run_pair(p, f, m, truth, centre, start, a.work) for p in (a.prep, a.baseline)]
        rows.append((label, res))

    def cell(r):
        deg, err, verdict, sec, rc = r
        if deg is None:
            return "error (exit %d) | | | %.1f" % (rc, sec)
        return "%.3f | %.4f | %s (exit %d) | %.1f" % (deg, err, verdict, rc, sec)

    load = os.getloadavg()
    with open(a.out, "w") as o:
        o.write("# Registration benchmark\n\n")
        o.write("Generated by `tests/bench/registration_bench.sh` (do not edit by hand): "
                "`pw-prep rtpi-register FIXED MOVING --initial START --json` with default options "
                "otherwise, the start 1 degree and (3, -3, 1) cm off the truth (bunny: 3 mm), for "
                "this build and the baseline `%s` in the same run. Errors: rotation angle, and "
                "translation at the moving scan's centre. The baseline has no verdict (`-`).\n\n"
                % a.baseline_label)
        o.write("- machine: %s, %d cores; load average at the end %.1f %.1f %.1f\n"
                % (platform.machine(), os.cpu_count() or 0, *load))
        o.write("- date: %s\n\n" % datetime.datetime.utcnow().strftime("%Y-%m-%d %H:%M UTC"))
        o.write("| pair | deg | m | verdict | s | %s deg | %s m | %s verdict | %s s |\n"
                % ((a.baseline_label,) * 4))
        o.write("|---|---|---|---|---|---|---|---|---|\n")
        for label, (mine, base) in rows:
            o.write("| %s | %s | %s |\n" % (label, cell(mine), cell(base)))
    print("registration_bench: wrote %s" % a.out, file=sys.stderr)


if __name__ == "__main__":
    main()
