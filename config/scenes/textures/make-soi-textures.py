#!/usr/bin/env python3
"""Regenerates the procedural textures of config/scenes/soi-*.toml (deterministic, no packages):
wallpaper, parquet, carpet, brick and three paintings, 256 x 256 RGB PNG each.
Usage: python3 make-soi-textures.py [OUTDIR] (default: this script's folder)."""
import math
import os
import random
import struct
import sys
import zlib

N = 256


def write_png(path, pixels):
    raw = b"".join(b"\x00" + bytes(v for px in row for v in px) for row in pixels)
    def chunk(tag, data):
        c = struct.pack(">I", len(data)) + tag + data
        return c + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", N, N, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def clamp(v):
    return max(0, min(255, int(round(v))))


def image(fn):
    return [[tuple(clamp(c) for c in fn(x, y)) for x in range(N)] for y in range(N)]


def wallpaper(x, y):  # stripes with a small diamond motif
    stripe = 1.0 if (x // 16) % 2 == 0 else 0.9
    d = abs((x % 32) - 16) + abs((y % 32) - 16)
    motif = 0.75 if d < 5 else 1.0
    return (225 * stripe * motif, 210 * stripe * motif, 170 * stripe)


def parquet(x, y):
    plank = (y // 32) + (7 * (x // 128))
    rnd = random.Random(plank)
    base = 120 + rnd.randint(-20, 20)
    grain = 12 * math.sin(0.35 * y + 3 * math.sin(0.05 * x + plank))
    seam = 0.6 if y % 32 == 0 or (x + 64 * (y // 32)) % 128 == 0 else 1.0
    return ((base + grain + 40) * seam, (base * 0.75 + grain) * seam, (base * 0.45) * seam)


RNG = random.Random(7)
CARPET = [[RNG.randint(-18, 18) for _ in range(N)] for _ in range(N)]


def carpet(x, y):
    ring = 0.5 + 0.5 * math.cos(math.hypot(x - 128, y - 128) / 9.0)
    n = CARPET[y][x]
    return (70 + 60 * ring + n, 40 + 20 * ring + n, 60 + 30 * (1 - ring) + n)


def brick(x, y):
    row = y // 24
    off = 24 if row % 2 else 0
    mortar = y % 24 < 3 or (x + off) % 48 < 3
    if mortar:
        return (190, 185, 175)
    rnd = random.Random(row * 31 + (x + off) // 48)
    s = rnd.randint(-25, 25)
    return (150 + s, 70 + s // 2, 50 + s // 3)


def painting(seed):
    rnd = random.Random(seed)
    blobs = [(rnd.uniform(0, N), rnd.uniform(0, N), rnd.uniform(20, 70),
              [rnd.randint(30, 250) for _ in range(3)]) for _ in range(9)]
    sky = [rnd.randint(40, 200) for _ in range(3)]

    def fn(x, y):
        c = [sky[k] * (0.6 + 0.4 * y / N) for k in range(3)]
        for bx, by, r, col in blobs:
            w = math.exp(-((x - bx) ** 2 + (y - by) ** 2) / (2 * r * r))
            c = [c[k] * (1 - w) + col[k] * w for k in range(3)]
        if x < 8 or y < 8 or x >= N - 8 or y >= N - 8:  # frame
            return (110, 80, 30)
        return c
    return fn


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    for name, fn in [("wallpaper", wallpaper), ("parquet", parquet), ("carpet", carpet),
                     ("brick", brick), ("painting-1", painting(1)), ("painting-2", painting(2)),
                     ("painting-3", painting(3))]:
        write_png(os.path.join(out, name + ".png"), image(fn))


if __name__ == "__main__":
    main()
