#!/usr/bin/python3
"""Soak test of the display wall (CTest label soak; docs/wall.md "Soak test").

Two phases on a 2x2 wall of four local MPI ranks (loopback, shared-memory transport), each
driven by one paced pw-client run (each view waits for its frame's statistics) on an orbit
whose one turn is the first 10% of the frames (the warm-up; afterwards the orbit repeats):

  test   PW_SOAK_FRAMES frames (default 10000) with the synthetic scene (--renderer test);
  model  PW_SOAK_MODEL_FRAMES frames (default 3000) with the out-of-core renderer
         (--renderer model, cpu backend, plp visibility) on a generated model (PLY ->
         pw-prep oct-gen, PW_SOAK_MODEL_POINTS points, default 2000000) whose node cache per
         rank is PW_SOAK_CACHE_FRACTION (default 0.1) of the model's node data.

The client starts first (it binds; the ranks connect). While it runs, every pw-server rank's
resident memory (/proc/PID/status VmRSS) and open file descriptors (/proc/PID/fd) are sampled
every PW_SOAK_INTERVAL seconds (default 0.5). A phase passes when
  - after warm-up each rank's resident memory stays flat: the median of the last k samples is
    less than 5% above the median of the first k post-warm-up samples (k = max(5, a tenth of
    the samples after warm-up): the model renderer's RSS moves by about 1.5 MiB from sample to
    sample as nodes are loaded and evicted);
  - no rank's fd count after warm-up exceeds its first post-warm-up count;
  - every view was answered, none resent, no message dropped (client and server counters),
    and every frame is coherent: all four tiles rendered that frame's view (view_seq), ok,
    no coherence violation counted, frame numbers strictly increasing;
  - the client and mpirun exit 0 (the quit message ends every rank) and rank 0's summary
    counts the frames and no render failure.
PW_SOAK_TILE (default 160x120) is the tile size. PW_SOAK_FRAMES=0 or PW_SOAK_MODEL_FRAMES=0
skips a phase. Writes into OUT (the build tree): soak.png (RSS over frames per rank),
soak.json (all numbers and samples), soak.md (the numbers docs/wall.md refers to), and per
phase server.log, client.log and the client's stats.json and stats.csv. Prints the numbers.
Exit status: 0 pass, 1 fail (one line per failed check), 77 when a required tool is missing
and PW_REQUIRE_TOOLS is not set.
"""
import argparse
import bisect
import json
import os
import platform
import signal
import socket
import statistics
import subprocess
import sys
import time

WARMUP_FRACTION = 0.1
MAX_RSS_GROWTH = 0.05
TAIL_SAMPLES = 5
RANKS = 4


def env_int(name, default):
    v = os.environ.get(name, "")
    try:
        return int(v) if v else default
    except ValueError:
        sys.exit(f"wall_soak: {name}={v!r} is not an integer")


def env_float(name, default):
    v = os.environ.get(name, "")
    try:
        return float(v) if v else default
    except ValueError:
        sys.exit(f"wall_soak: {name}={v!r} is not a number")


def warmup(frames):
    """Warm-up frames: the first 10%, which is one turn of the orbit (so after warm-up every
    view repeats one already rendered, and new resident memory is not first-visit state)."""
    return max(1, int(round(WARMUP_FRACTION * frames)))


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def write_wall(path, tile_w, tile_h, model):
    with open(path, "w") as f:
        f.write("# 2x2 soak-test wall of four local ranks\n[wall]\ncolumns = 2\nrows = 2\n"
                f"tile_width = {tile_w}\ntile_height = {tile_h}\n"
                "[view]\nmode = \"fov\"\nfov_y_deg = 60.0\nnear = 0.05\nfar = 1000.0\n")
        if model:
            f.write(f"[model]\npath = \"{model}\"\n")
        for r in range(RANKS):
            f.write(f"[[tile]]\nrank = {r}\ncolumn = {r % 2}\nrow = {r // 2}\n")


def generate_model(prep, out, points, log):
    """A coloured scene (checkered ground, a sphere, two walls) in [-4, 4]^2 x [-1, 3] as a
    binary PLY, turned into a model by pw-prep oct-gen. Reused when it exists with the same
    point count."""
    import numpy as np
    model = os.path.join(out, "model")
    marker = os.path.join(out, "model.points")
    if os.path.isfile(os.path.join(model, "model.json")) and os.path.isfile(marker):
        if open(marker).read().strip() == str(points):
            return model
    rng = np.random.default_rng(7)
    n_ground, n_sphere = points * 4 // 10, points * 3 // 10
    n_walls = points - n_ground - n_sphere
    xyz = np.empty((points, 3))
    rgb = np.empty((points, 3), dtype=np.uint8)
    g = slice(0, n_ground)
    xyz[g, 0] = rng.uniform(-4, 4, n_ground)
    xyz[g, 1] = -1.0
    xyz[g, 2] = rng.uniform(-4, 4, n_ground)
    dark = ((np.floor(xyz[g, 0]) + np.floor(xyz[g, 2])).astype(int) & 1).astype(bool)
    rgb[g] = np.where(dark[:, None], [50, 80, 120], [200, 200, 160])
    s = slice(n_ground, n_ground + n_sphere)
    d = rng.normal(size=(n_sphere, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    xyz[s] = d
    rgb[s] = (127 * (d + 1)).astype(np.uint8)
    w = slice(n_ground + n_sphere, points)
    a, h = rng.uniform(-4, 4, n_walls), rng.uniform(-1, 3, n_walls)
    back = np.arange(n_walls) % 2 == 1
    xyz[w, 0] = np.where(back, a, -4.0)
    xyz[w, 1] = h
    xyz[w, 2] = np.where(back, -4.0, a)
    rgb[w] = np.where(back[:, None], [230, 80, 40], [40, 120, 230])
    rec = np.empty(points, dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("r", "u1"),
                                  ("g", "u1"), ("b", "u1")])
    rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    rec["r"], rec["g"], rec["b"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    ply = os.path.join(out, "scene.ply")
    with open(ply, "wb") as f:
        f.write(("ply\nformat binary_little_endian 1.0\nelement vertex %d\n"
                 "property double x\nproperty double y\nproperty double z\n"
                 "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
                 % points).encode())
        f.write(rec.tobytes())
    subprocess.run(["rm", "-rf", model], check=True)
    with open(log, "w") as lf:
        rc = subprocess.run([prep, "oct-gen", ply, "-o", model, "--capacity", "5000"],
                            stdout=lf, stderr=subprocess.STDOUT).returncode
    if rc != 0:
        raise RuntimeError(f"pw-prep oct-gen failed (exit {rc}); see {log}")
    os.remove(ply)
    with open(marker, "w") as f:
        f.write(str(points))
    return model


def node_data_bytes(model):
    return sum(os.path.getsize(os.path.join(model, f)) for f in os.listdir(model)
               if f.startswith("data-") and f.endswith(".bin"))


def read_rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise OSError(f"/proc/{pid}/status has no VmRSS")


def kill_group(p):
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    p.wait()


def run_phase(name, a, out, frames, interval, server_args, cfg, orbit, failures):
    """One mpirun + pw-client run. Returns the phase's numbers; appends failed checks."""
    os.makedirs(out, exist_ok=True)
    status = os.path.join(out, "status")
    subprocess.run(["rm", "-rf", status], check=True)
    os.makedirs(status)
    ve, se = f"tcp://127.0.0.1:{free_port()}", f"tcp://127.0.0.1:{free_port()}"
    cmd = [a.mpiexec, "-n", str(RANKS), "--oversubscribe", "--bind-to", "none", "--mca", "btl",
           "self,vader", "--mca", "oob_tcp_if_include", "lo", a.server, "--wall", cfg,
           "--view-endpoint", ve, "--stats-endpoint", se, "--status-dir", status, "--json",
           "--poll-ms", "5", "--hang-timeout", "120"] + server_args
    server_log = os.path.join(out, "server.log")
    stats_json, stats_csv = os.path.join(out, "stats.json"), os.path.join(out, "stats.csv")
    for f in (stats_json, stats_csv):
        if os.path.exists(f):
            os.remove(f)
    # The client binds first and the ranks connect to it. A client started just after the ranks
    # came up can lose the first frame's statistics (a resend): rank 0's two sockets retry their
    # connects on separate back-off timers, and the view socket can be up before the stats one.
    client_cmd = [a.client, "--view-endpoint", ve, "--stats-endpoint", se, "--paced", "--frames",
                  str(frames), "--rate", "30", "--quit", "--stats-json", stats_json,
                  "--stats-csv", stats_csv, "--stats-timeout", "60", "--connect-timeout", "180",
                  "--orbit-center", *map(str, orbit["center"]), "--orbit-radius",
                  str(orbit["radius"]), "--orbit-height", str(orbit["height"]),
                  "--orbit-period", repr(orbit["period_frames"] / 30.0)]
    t0 = time.monotonic()
    clog = open(os.path.join(out, "client.log"), "w")
    client = subprocess.Popen(client_cmd, stdout=clog, stderr=subprocess.STDOUT)
    time.sleep(0.5)
    slog = open(server_log, "w")
    server = subprocess.Popen(cmd, stdout=slog, stderr=subprocess.STDOUT, start_new_session=True)
    fail = lambda msg: failures.append(f"{name}: {msg}")
    res = {"frames_requested": frames, "warmup_frames": orbit["period_frames"]}

    def server_tail():
        slog.flush()
        return "".join(open(server_log).readlines()[-10:])

    def stop(msg):
        kill_group(server)
        client.kill()
        client.wait()
        fail(msg)
        return res

    # The ranks' process ids, from --status-dir.
    pids = {}
    deadline = time.monotonic() + 180
    while len(pids) < RANKS:
        for r in range(RANKS):
            p = os.path.join(status, f"rank{r}.pid")
            if r not in pids and os.path.isfile(p):
                txt = open(p).read().strip()
                if txt:
                    pids[r] = int(txt)
        if server.poll() is not None:
            return stop(f"mpirun exited {server.returncode} before all ranks started:\n{server_tail()}")
        if client.poll() is not None:
            return stop(f"pw-client exited {client.returncode} before all ranks started")
        if time.monotonic() > deadline:
            return stop(f"only ranks {sorted(pids)} wrote their pid within 180 s:\n{server_tail()}")
        time.sleep(0.1)

    samples = []  # (monotonic time, {rank: (rss_kb, fds)})
    lost = set()
    next_t = time.monotonic()
    last_print = next_t
    while client.poll() is None:
        now = time.monotonic()
        if now >= next_t:
            row = {}
            for r, pid in pids.items():
                try:
                    row[r] = (read_rss_kb(pid), len(os.listdir(f"/proc/{pid}/fd")))
                except OSError:
                    lost.add(r)
            if lost:  # the quit message ended the ranks, or one died (the checks below tell)
                break
            samples.append((now, row))
            next_t += interval
            if now - last_print >= 30:
                last_print = now
                print(f"wall_soak: {name}: {now - t0:.0f} s, rank RSS MiB "
                      + " ".join(f"{row[r][0] / 1024:.1f}" for r in sorted(row)), flush=True)
        if server.poll() is not None:
            break
        time.sleep(min(0.05, max(0.0, next_t - time.monotonic())))
    # After the quit message the ranks end first and the client writes its statistics; a client
    # still waiting 30 s after mpirun ended (a rank died) is killed.
    give_up, client_killed = time.monotonic() + 120, False
    while client.poll() is None:
        if server.poll() is not None:
            give_up = min(give_up, time.monotonic() + 30)
        if time.monotonic() > give_up:
            client.kill()
            client_killed = True
            break
        time.sleep(0.05)
    client_rc = client.wait()
    t_client_exit = time.monotonic()
    clog.close()
    try:
        server_rc = server.wait(timeout=120)
    except subprocess.TimeoutExpired:
        kill_group(server)
        server_rc = None
    slog.close()
    res["elapsed_s"] = time.monotonic() - t0
    res["ranks_gone_before_client_exit"] = sorted(lost)
    if client_killed:
        fail("pw-client still waited for frames after the wall ended; killed")
    elif client_rc != 0:
        fail(f"pw-client exited {client_rc}: {open(os.path.join(out, 'client.log')).read()[-500:]}")
    if server_rc is None:
        fail("mpirun did not end within 120 s after the client's quit message")
    elif server_rc != 0:
        fail(f"mpirun exited {server_rc}:\n{''.join(open(server_log).readlines()[-10:])}")
    if not os.path.isfile(stats_json):
        fail(f"pw-client wrote no {stats_json}")
        return res

    # Client statistics: drops and coherence, frame by frame.
    st = json.load(open(stats_json))
    recs = st["frames"]
    res.update({k: st[k] for k in ("views_sent", "frames_answered", "resends", "elapsed_s",
                                   "frames_per_s", "coherence_violations",
                                   "server_dropped_messages", "stats_dropped")})
    res["client_elapsed_s"] = res.pop("elapsed_s")
    res["elapsed_s"] = time.monotonic() - t0
    res["wall_ms_p50"] = st["wall_ms"]["p50"]
    if st["views_sent"] != frames or st["frames_answered"] != frames:
        fail(f"{st['views_sent']} views sent, {st['frames_answered']} answered, {frames} wanted")
    for k in ("resends", "server_dropped_messages", "stats_dropped", "coherence_violations"):
        if st[k] != 0:
            fail(f"client summary: {k} = {st[k]}")
    bad = judge_frames(recs)
    res["incoherent_or_dropped_frames"] = len(bad)
    if bad:
        fail(f"{len(bad)} dropped or incoherent frames, first: {bad[0]}")

    # Rank 0's summary line.
    summary = None
    for line in open(server_log):
        line = line.strip()
        if line.startswith("{") and '"coherence_violations"' in line:
            try:
                summary = json.loads(line)
            except json.JSONDecodeError:
                pass
    if summary is None:
        fail("rank 0 printed no --json summary")
    else:
        res["server_summary"] = summary
        if summary.get("frames") != frames:
            fail(f"rank 0 counted {summary.get('frames')} frames, {frames} sent")
        for k in ("coherence_violations", "render_failures", "dropped_messages"):
            if summary.get(k, 0) != 0:
                fail(f"rank 0 summary: {k} = {summary[k]}")

    # Samples against frames: the client's send times are relative to its own start, which is
    # its exit time less its elapsed time (accurate to the time it takes to write the stats).
    t_start = t_client_exit - st["elapsed_s"]
    sends = [f["send_s"] for f in recs]
    pts = []
    for t, row in samples:
        k = bisect.bisect_right(sends, t - t_start)
        pts.append({"t": t - t0, "frame": k, "ranks": {r: list(v) for r, v in row.items()}})
    res["samples"] = pts
    warm = [p for p in pts if p["frame"] >= orbit["period_frames"]]
    if len(warm) < TAIL_SAMPLES + 1:
        fail(f"only {len(warm)} samples after warm-up (interval {interval} s): too short to judge")
        return res
    res["ranks"], problems = judge_memory(pts, warm)
    for x in problems:
        fail(x)
    res["samples_after_warmup"] = len(warm)
    return res


def judge_frames(recs):
    """Per-frame records of pw-client --stats-json: the dropped or incoherent ones, one line
    each (a view not answered, a coherence violation counted, a frame number not after the
    previous one, tiles not from exactly ranks 0..3, a tile that rendered another view or
    failed)."""
    bad, last_frame = [], -1
    for f in recs:
        why = None
        if not f.get("answered"):
            why = "not answered"
        elif f["coherence_violations"] != 0:
            why = f"coherence_violations {f['coherence_violations']}"
        elif f["frame"] <= last_frame:
            why = f"frame number {f['frame']} after {last_frame}"
        elif sorted(t["rank"] for t in f["tiles"]) != list(range(RANKS)):
            why = f"tiles from ranks {[t['rank'] for t in f['tiles']]}"
        else:
            for t in f["tiles"]:
                if t["view_seq"] != f["seq"] or not t["ok"]:
                    why = f"rank {t['rank']} view_seq {t['view_seq']} ok {t['ok']}"
                    break
        if f.get("answered"):
            last_frame = max(last_frame, f["frame"])
        if why:
            bad.append(f"view {f['seq']}: {why}")
    return bad


def judge_memory(pts, warm):
    """Samples (all, and those after warm-up; each {"ranks": {r: [rss_kb, fds]}}): per-rank
    numbers and the failed checks (RSS median of the last k samples at least 5% above the median
    of the first k after warm-up, k = max(5, a tenth of the samples after warm-up); any fd count
    after warm-up above the first one)."""
    ranks, problems = {}, []
    for r in range(RANKS):
        rss = [p["ranks"][r][0] for p in warm]
        fds = [p["ranks"][r][1] for p in warm]
        k = max(TAIL_SAMPLES, len(rss) // 10)
        first, last = statistics.median(rss[:k]), statistics.median(rss[-k:])
        growth = (last - first) / first
        all_rss = [p["ranks"][r][0] for p in pts]
        ranks[r] = {"rss_first_mib": first / 1024, "rss_first_sample_mib": rss[0] / 1024,
                    "rss_last_mib": last / 1024, "growth": growth,
                    "rss_min_mib": min(all_rss) / 1024, "rss_max_mib": max(all_rss) / 1024,
                    "fds_first": fds[0], "fds_max": max(fds), "fds_last": fds[-1]}
        if growth >= MAX_RSS_GROWTH:
            problems.append(f"rank {r}: resident memory grew {100 * growth:.1f}% after warm-up "
                            f"({first / 1024:.1f} -> {last / 1024:.1f} MiB)")
        if max(fds) > fds[0]:
            problems.append(f"rank {r}: open fds grew after warm-up ({fds[0]} -> max {max(fds)})")
    return ranks, problems


def self_test():
    """The judges on made-up records: each fault must be found, clean runs must pass."""
    def frame(seq, fr, **kw):
        f = {"seq": seq, "answered": True, "frame": fr, "coherence_violations": 0,
             "tiles": [{"rank": r, "view_seq": seq, "ok": True} for r in range(RANKS)]}
        f.update(kw)
        return f
    good = [frame(k, k) for k in range(1, 50)]
    checks = [("clean frames", judge_frames(good) == [])]
    cases = {"not answered": {"answered": False}, "coherence_violations": {"coherence_violations": 1},
             "frame number": {"frame": 3},
             "tiles from ranks": {"tiles": [{"rank": r, "view_seq": 10, "ok": True} for r in (0, 1, 1, 3)]},
             "view_seq 9": {"tiles": [{"rank": r, "view_seq": 9 if r == 2 else 10, "ok": True}
                                      for r in range(RANKS)]},
             "ok False": {"tiles": [{"rank": r, "view_seq": 10, "ok": r != 1} for r in range(RANKS)]}}
    for what, kw in cases.items():
        recs = [frame(k, k, **kw) if k == 10 else frame(k, k) for k in range(1, 50)]
        bad = judge_frames(recs)
        checks.append((what, len(bad) == 1 and bad[0].startswith("view 10: ") and what in bad[0]))

    def samples(rss_fn, fd_fn, n=100):
        return [{"ranks": {r: [rss_fn(k, r), fd_fn(k, r)] for r in range(RANKS)}} for k in range(n)]
    flat = samples(lambda k, r: 20000 + (300 if k % 3 == 0 else -300), lambda k, r: 15)
    checks.append(("flat noisy RSS", judge_memory(flat, flat)[1] == []))
    one_low = samples(lambda k, r: 19000 if k == 0 else 20000, lambda k, r: 15)
    checks.append(("one low first sample", judge_memory(one_low, one_low)[1] == []))
    leak = samples(lambda k, r: 20000 + (12 * k if r == 3 else 0), lambda k, r: 15)
    p = judge_memory(leak, leak)[1]
    checks.append(("6% RSS growth on rank 3", len(p) == 1 and p[0].startswith("rank 3: resident")))
    fd = samples(lambda k, r: 20000, lambda k, r: 15 + (k == 60 and r == 1))
    p = judge_memory(fd, fd)[1]
    checks.append(("one extra fd on rank 1", len(p) == 1 and p[0].startswith("rank 1: open fds")))
    for what, ok in checks:
        print(f"wall_soak --self-test: {'ok  ' if ok else 'FAIL'} {what}")
    sys.exit(0 if all(ok for _, ok in checks) else 1)


def plot(path, phases):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    shown = [(n, p) for n, p in phases.items() if p.get("samples")]
    fig, axes = plt.subplots(1, max(1, len(shown)), figsize=(5.2 * max(1, len(shown)), 3.2),
                             dpi=90, squeeze=False)
    for ax, (name, p) in zip(axes[0], shown):
        for r in range(RANKS):
            ax.plot([s["frame"] for s in p["samples"]],
                    [s["ranks"][r][0] / 1024 for s in p["samples"]], label=f"rank {r}", lw=1)
        ax.axvline(p["warmup_frames"], color="gray", ls="--", lw=0.8)
        ax.set_title(f"--renderer {name}: {p['frames_requested']} frames", fontsize=9)
        ax.set_xlabel("frame")
        ax.set_ylabel("VmRSS (MiB)")
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mpiexec")
    ap.add_argument("--bin-dir", help="directory of pw-server, pw-client, pw-prep")
    ap.add_argument("--out", help="output directory (build tree)")
    ap.add_argument("--self-test", action="store_true",
                    help="check the pass/fail rules on made-up statistics and samples, and exit")
    a = ap.parse_args()
    if a.self_test:
        self_test()
    if not (a.mpiexec and a.bin_dir and a.out):
        ap.error("--mpiexec, --bin-dir and --out are required")
    a.server, a.client, a.prep = (os.path.join(a.bin_dir, b)
                                  for b in ("pw-server", "pw-client", "pw-prep"))
    require = os.environ.get("PW_REQUIRE_TOOLS") == "1"
    missing = [b for b in (a.server, a.client, a.prep) if not os.access(b, os.X_OK)]
    if not (os.access(a.mpiexec, os.X_OK)):
        missing.append(a.mpiexec)
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        missing.append(f"python module ({e})")
    if missing:
        print(f"wall_soak: missing {', '.join(missing)}", file=sys.stderr)
        sys.exit(1 if require else 77)

    frames = env_int("PW_SOAK_FRAMES", 10000)
    model_frames = env_int("PW_SOAK_MODEL_FRAMES", 3000)
    interval = env_float("PW_SOAK_INTERVAL", 0.5)
    fraction = env_float("PW_SOAK_CACHE_FRACTION", 0.1)
    points = env_int("PW_SOAK_MODEL_POINTS", 2000000)
    tile = os.environ.get("PW_SOAK_TILE", "160x120")
    try:
        tw, th = (int(v) for v in tile.split("x"))
    except ValueError:
        sys.exit(f"wall_soak: PW_SOAK_TILE={tile!r} is not WIDTHxHEIGHT")
    os.makedirs(a.out, exist_ok=True)
    for k, v in {"EGL_PLATFORM": "surfaceless", "OMPI_ALLOW_RUN_AS_ROOT": "1",
                 "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}.items():
        os.environ.setdefault(k, v)
    os.environ.setdefault("LP_NUM_THREADS", "1")

    t_all = time.monotonic()
    failures, phases, info = [], {}, {}
    if frames > 0:
        cfg = os.path.join(a.out, "test-wall.toml")
        write_wall(cfg, tw, th, None)
        print(f"wall_soak: test renderer, {frames} frames on a 2x2 wall of {tw}x{th} tiles",
              flush=True)
        phases["test"] = run_phase(
            "test", a, os.path.join(a.out, "test"), frames, interval,
            ["--renderer", "test", "--no-model-check", "--test-points", "20000"], cfg,
            {"center": (0, 0, 0), "radius": 3, "height": 0.5,
             "period_frames": warmup(frames)}, failures)
    if model_frames > 0:
        t_gen = time.monotonic()
        try:
            model = generate_model(a.prep, a.out, points, os.path.join(a.out, "prep.log"))
        except RuntimeError as e:
            failures.append(f"model: {e}")
            model = None
        if model:
            data = node_data_bytes(model)
            cache_mb = max(1, round(fraction * data / 2**20))
            info["model"] = {"points": points, "node_data_mib": data / 2**20,
                             "cache_mib": cache_mb, "cache_fraction": cache_mb * 2**20 / data,
                             "generate_s": time.monotonic() - t_gen}
            cfg = os.path.join(a.out, "model-wall.toml")
            write_wall(cfg, tw, th, model)
            print(f"wall_soak: model renderer, {model_frames} frames, {points} points, node data "
                  f"{data / 2**20:.1f} MiB, cache {cache_mb} MiB per rank "
                  f"({100 * cache_mb * 2**20 / data:.1f}%)", flush=True)
            phases["model"] = run_phase(
                "model", a, os.path.join(a.out, "model"), model_frames, interval,
                ["--renderer", "model", "--backend", "cpu", "--visibility", "plp", "--budget",
                 "300000", "--cache-mb", str(cache_mb)], cfg,
                {"center": (0, 0, 0), "radius": 2.5, "height": 0.3,
                 "period_frames": warmup(model_frames)}, failures)
    total = time.monotonic() - t_all

    # Numbers.
    lines = []
    for name, p in phases.items():
        head = (f"{name}: {p.get('frames_answered', 0)}/{p['frames_requested']} frames in "
                f"{p.get('elapsed_s', 0):.1f} s ({p.get('frames_per_s', 0):.1f} frames/s, wall "
                f"p50 {p.get('wall_ms_p50', 0):.1f} ms), resends {p.get('resends', '-')}, "
                f"dropped {p.get('server_dropped_messages', '-')}/{p.get('stats_dropped', '-')}, "
                f"incoherent or dropped frames {p.get('incoherent_or_dropped_frames', '-')}, "
                f"{p.get('samples_after_warmup', 0)} samples after warm-up")
        lines.append(head)
        for r, rr in sorted(p.get("ranks", {}).items()):
            lines.append(f"  rank {r}: RSS {rr['rss_first_mib']:.1f} -> {rr['rss_last_mib']:.1f} MiB "
                         f"({100 * rr['growth']:+.2f}%; whole run {rr['rss_min_mib']:.1f}.."
                         f"{rr['rss_max_mib']:.1f}), fds {rr['fds_first']} -> {rr['fds_last']} "
                         f"(max {rr['fds_max']})")
    lines.append(f"total {total:.1f} s")
    print("\n".join(lines))

    plot_path = os.path.join(a.out, "soak.png")
    plot(plot_path, phases)
    try:
        load = os.getloadavg()
    except OSError:
        load = (0, 0, 0)
    info.update({"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                 "machine": f"{platform.node()} ({os.cpu_count()} cores)",
                 "load_1m": load[0], "total_s": total, "tile": [tw, th],
                 "interval_s": interval, "passed": not failures, "failures": failures})
    json.dump({"info": info, "phases": phases}, open(os.path.join(a.out, "soak.json"), "w"),
              indent=1)
    with open(os.path.join(a.out, "soak.md"), "w") as f:
        f.write(f"Soak test, {info['date']}, {info['machine']}, load {load[0]:.1f}, "
                f"2x2 wall of {tw}x{th} tiles, {'passed' if not failures else 'FAILED'} "
                f"in {total:.0f} s.\n\n")
        if "model" in info:
            m = info["model"]
            f.write(f"Model: {m['points']} points, {m['node_data_mib']:.1f} MiB node data, cache "
                    f"{m['cache_mib']} MiB per rank ({100 * m['cache_fraction']:.1f}%).\n\n")
        f.write("| renderer | frames | time s | rank | RSS after warm-up MiB | RSS end MiB | growth | fds after warm-up / max / end |\n")
        f.write("|---|---|---|---|---|---|---|---|\n")
        for name, p in phases.items():
            for r, rr in sorted(p.get("ranks", {}).items()):
                f.write(f"| {name} | {p.get('frames_answered', 0)} | {p.get('elapsed_s', 0):.0f} | "
                        f"{r} | {rr['rss_first_mib']:.1f} | {rr['rss_last_mib']:.1f} | "
                        f"{100 * rr['growth']:+.2f}% | {rr['fds_first']} / {rr['fds_max']} / "
                        f"{rr['fds_last']} |\n")
    print(f"wall_soak: wrote {plot_path}, soak.json, soak.md in {a.out}")
    if failures:
        for x in failures:
            print(f"wall_soak: FAIL {x}", file=sys.stderr)
        sys.exit(1)
    print("wall_soak: passed")


if __name__ == "__main__":
    main()
