#!/usr/bin/python3
"""What a user does by hand in the demo (deploy/demo.sh), simulated.

usage:
  demo_user.py strip-pose IN.rtpi OUT.rtpi
      Copies an rtpi scan with the identity pose (docs/formats/rtpi.md, bytes 16-71): a scanner
      set up on a tripod whose position nobody surveyed. Its points stay in the scanner frame.
  demo_user.py picks GROUND_TRUTH_JSON CAMERA OUT.picks [--count 10] [--noise-px 0.5] [--seed 1]
      Simulates a user picking 2-D/3-D pairs for `colorize --picks`: COUNT points of the scanned
      surfaces that the photo CAMERA shows, spread over the photo, each written with its pixel
      plus Gaussian noise of NOISE_PX (seeded) as a pw-image-correspondences 1 text file
      (docs/formats/correspondences.md). The ground truth is read only to simulate the picking:
      the true surface points of the scans (the <station>.truth files), their visibility from the
      camera (a z-buffer of those points) and their pixels. Nothing else of the camera is used.
  demo_user.py scan-pose CAMERA_POSE.json TRANSFORMS SCAN_NAME OUT.json
      Writes the camera pose relative to the frame of scan SCAN_NAME: the pose (world ->
      camera) composed with the scan's registration transform (scan -> world,
      docs/formats/transforms.md), so that `colorize --pose OUT.json` colours that scan.
"""
import argparse
import json
import os
import struct
import sys

import numpy as np


def fail(msg):
    raise SystemExit(f"demo_user: {msg}")


def strip_pose(args):
    with open(args.input, "rb") as f:
        data = bytearray(f.read())
    if len(data) < 92 or data[:8] != b"PWRTPI\0\0":
        fail(f"{args.input}: not an rtpi file (bad magic or shorter than its header)")
    if struct.unpack_from("<I", data, 8)[0] != 1:
        fail(f"{args.input}: rtpi version {struct.unpack_from('<I', data, 8)[0]}, expected 1")
    struct.pack_into("<7d", data, 16, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    with open(args.output, "wb") as f:
        f.write(data)


def quat_to_matrix(w, x, y, z):
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def read_truth(path):
    """True world-frame-free samples of a .truth file: (r, theta, phi, flags)."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 32 or data[:8] != b"PWTRUTH\0":
        fail(f"{path}: not a truth file (bad magic)")
    version, rec, s, n = struct.unpack_from("<IIQQ", data, 8)
    if version != 1 or rec != 32:
        fail(f"{path}: truth version {version}, record size {rec}; expected 1 and 32")
    if len(data) != 32 + 4 * s + 32 * n:
        fail(f"{path}: {len(data)} bytes, expected {32 + 4 * s + 32 * n}")
    dt = np.dtype([("r", "<f8"), ("theta", "<f8"), ("phi", "<f8"), ("object", "<u2"),
                   ("flags", "<u2"), ("refl", "u1"), ("rgb", "u1", 3)])
    return np.frombuffer(data, dtype=dt, count=n, offset=32 + 4 * s)


def picks(args):
    with open(args.ground_truth) as f:
        gt = json.load(f)
    if gt.get("format") != "pointwall-ground-truth" or gt.get("version") != 1:
        fail(f"{args.ground_truth}: not a version 1 ground-truth file")
    cams = {c["name"]: c for c in gt["cameras"]}
    if args.camera not in cams:
        fail(f"{args.ground_truth}: no camera named '{args.camera}'")
    cam = cams[args.camera]
    base = os.path.dirname(args.ground_truth)

    # True surface points of every scan in the world frame (mixed pixels have no surface).
    pts = []
    for st in gt["stations"]:
        t = read_truth(os.path.join(base, st["truth_file"]))
        t = t[(t["flags"] & 1) == 0]
        local = np.stack([t["r"] * np.cos(t["phi"]) * np.cos(t["theta"]),
                          t["r"] * np.cos(t["phi"]) * np.sin(t["theta"]),
                          t["r"] * np.sin(t["phi"])], axis=1)
        pose = st["pose"]
        rot = quat_to_matrix(*pose["quaternion_wxyz"])
        pts.append(local @ rot.T + np.array(pose["position"]))
    world = np.concatenate(pts)

    # Projection (docs/formats/ground-truth.md).
    w2c = cam["world_to_camera"]
    xc = world @ np.array(w2c["R"]).T + np.array(w2c["t"])
    front = xc[:, 2] > 0.1
    world, xc = world[front], xc[front]
    x, y = xc[:, 0] / xc[:, 2], xc[:, 1] / xc[:, 2]
    r2 = x * x + y * y
    d = 1 + cam["k1"] * r2 + cam["k2"] * r2 * r2 + cam["k3"] * r2 ** 3
    u = cam["fx"] * x * d + cam["cx"]
    v = cam["fy"] * y * d + cam["cy"]
    width, height, margin = cam["width"], cam["height"], 12
    # Only rays within the lens's field of view: beyond the fold of the distortion polynomial
    # (where r (1 + k1 r^2 + ...) stops growing) points far outside the photo map into it.
    k1, k2, k3 = cam["k1"], cam["k2"], cam["k3"]
    grows = 1 + 3 * k1 * r2 + 5 * k2 * r2 ** 2 + 7 * k3 * r2 ** 3 > 0
    in_fov = (np.abs(x) <= 1.5 * width / (2 * cam["fx"])) & (np.abs(y) <= 1.5 * height / (2 * cam["fy"]))
    inside = grows & in_fov & (u >= margin) & (u <= width - 1 - margin) & (v >= margin) & (v <= height - 1 - margin)
    world, u, v, z = world[inside], u[inside], v[inside], xc[inside, 2]
    if len(z) == 0:
        fail(f"camera '{args.camera}': no scanned point inside the photo")

    # Visibility: a z-buffer of the points on 6 x 6 pixel cells; a point is a candidate if it is
    # the front surface of its cell and the occupied cells around it (at least 6 of the 3 x 3)
    # lie at the same depth (a clear surface, not an occlusion edge a user would not pick on).
    cell = 6
    cw, ch = (width + cell - 1) // cell, (height + cell - 1) // cell
    ci, cj = (u // cell).astype(int), (v // cell).astype(int)
    zmin = np.full((ch, cw), np.inf)
    np.minimum.at(zmin, (cj, ci), z)
    pad = np.pad(zmin, 1, constant_values=np.inf)
    near = np.stack([pad[1 + dj:1 + dj + ch, 1 + di:1 + di + cw]
                     for dj in (-1, 0, 1) for di in (-1, 0, 1)])
    occupied = np.isfinite(near)
    lo = np.where(occupied, near, np.inf).min(axis=0)
    hi = np.where(occupied, near, -np.inf).max(axis=0)
    flat = (occupied.sum(axis=0) >= 6) & np.isfinite(zmin)
    flat[flat] = hi[flat] - lo[flat] <= 0.02 * zmin[flat]
    cand = (z <= zmin[cj, ci] * 1.005 + 0.002) & flat[cj, ci]
    idx = np.nonzero(cand)[0]

    # One pick per region of a 4 x 3 grid (two where others had none) over the photo, regions in a seeded random order.
    rng = np.random.default_rng(args.seed)
    region = (u[idx] * 4 // width).astype(int) + 4 * (v[idx] * 3 // height).astype(int)
    chosen = []
    order = rng.permutation(12)
    for g in np.concatenate([order, order]):  # a second round where regions had nothing
        members = np.setdiff1d(idx[region == g], chosen)
        if len(members):
            chosen.append(rng.choice(members))
        if len(chosen) == args.count:
            break
    if len(chosen) < 4:
        fail(f"camera '{args.camera}': only {len(chosen)} pickable points, at least 4 needed")
    chosen = np.array(chosen)
    noise = rng.normal(0.0, args.noise_px, size=(len(chosen), 2))
    with open(args.output, "w") as f:
        f.write("pw-image-correspondences 1\n")
        f.write(f"# {args.camera}: {len(chosen)} picks, pixel noise {args.noise_px} px (seed {args.seed})\n")
        f.write("# u v X Y Z\n")
        for k, i in enumerate(chosen):
            f.write(f"{u[i] + noise[k, 0]:.3f} {v[i] + noise[k, 1]:.3f} "
                    f"{world[i, 0]:.6f} {world[i, 1]:.6f} {world[i, 2]:.6f}\n")


def scan_pose(args):
    with open(args.pose) as f:
        p = json.load(f)
    if p.get("format") != "pw-camera-pose" or p.get("version") != 1:
        fail(f"{args.pose}: not a pw-camera-pose 1 file")
    rc, tc = np.array(p["R"], dtype=float).reshape(3, 3), np.array(p["t"], dtype=float)
    found = None
    with open(args.transforms) as f:
        lines = [ln.split() for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines or lines[0] != ["pw-transforms", "1"]:
        fail(f"{args.transforms}: not a pw-transforms 1 file")
    for ln in lines[1:]:
        if len(ln) == 9 and ln[0] == "scan" and ln[1] == args.scan:
            found = [float(x) for x in ln[2:]]
    if found is None:
        fail(f"{args.transforms}: no scan named '{args.scan}'")
    rk, tk = quat_to_matrix(*found[:4]), np.array(found[4:])
    r, t = rc @ rk, rc @ tk + tc
    with open(args.output, "w") as f:
        json.dump({"format": "pw-camera-pose", "version": 1, "R": [float(x) for x in r.ravel()],
                   "t": [float(x) for x in t]}, f)
        f.write("\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("strip-pose")
    a.add_argument("input")
    a.add_argument("output")
    a.set_defaults(func=strip_pose)
    a = sub.add_parser("picks")
    a.add_argument("ground_truth")
    a.add_argument("camera")
    a.add_argument("output")
    a.add_argument("--count", type=int, default=10)
    a.add_argument("--noise-px", type=float, default=0.5)
    a.add_argument("--seed", type=int, default=1)
    a.set_defaults(func=picks)
    a = sub.add_parser("scan-pose")
    a.add_argument("pose")
    a.add_argument("transforms")
    a.add_argument("scan")
    a.add_argument("output")
    a.set_defaults(func=scan_pose)
    args = ap.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
