#!/usr/bin/python3
"""Writes colorize's intrinsics and pose files for every camera of a simulation.

usage: demo_cameras.py GROUND_TRUTH_JSON OUT_DIR

For each camera c of ground-truth.json (docs/formats/ground-truth.md) writes OUT_DIR/c.intrinsics.json
(pw-intrinsics 1) and OUT_DIR/c.pose.json (pw-camera-pose 1), and prints one line per camera:
"<image file> <intrinsics file> <pose file>". The photos of a simulation have known poses; with
real photos the poses come from picked correspondences instead (colorize --picks).
"""
import json
import os
import sys


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        raise SystemExit(2)
    gt_path, out = sys.argv[1:]
    with open(gt_path) as f:
        gt = json.load(f)
    if gt.get("format") != "pointwall-ground-truth" or gt.get("version") != 1:
        raise SystemExit(f"demo_cameras: {gt_path}: not a version 1 ground-truth file")
    os.makedirs(out, exist_ok=True)
    base = os.path.dirname(gt_path)
    for cam in gt["cameras"]:
        name = cam["name"]
        k = os.path.join(out, name + ".intrinsics.json")
        p = os.path.join(out, name + ".pose.json")
        with open(k, "w") as f:
            json.dump({"format": "pw-intrinsics", "version": 1, "width": cam["width"],
                       "height": cam["height"], "fx": cam["fx"], "fy": cam["fy"], "cx": cam["cx"],
                       "cy": cam["cy"], "distortion": [cam["k1"], cam["k2"], 0.0, 0.0, cam["k3"]]}, f)
        w2c = cam["world_to_camera"]
        with open(p, "w") as f:
            json.dump({"format": "pw-camera-pose", "version": 1,
                       "R": [v for row in w2c["R"] for v in row], "t": w2c["t"]}, f)
        print(os.path.join(base, cam["image_file"]), k, p)


if __name__ == "__main__":
    main()
