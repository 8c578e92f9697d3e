#!/usr/bin/env python3
"""Top-down slice of occupied voxels, vision alone beside fused, over the true surface.

slice_png.py SCENE.ply ZMIN ZMAX XMIN XMAX YMIN YMAX OUT.png A/occupied.ply [B/occupied.ply ...]
One panel per model, left to right. Each panel: true surface samples in the z band grey; occupied voxels in the band green where
a true voxel lies within one voxel, red where none does (false positives). SLICE_SCALE=N: N pixels per voxel
(default 3). No dependencies."""
import math
import os
import struct
import sys
import zlib

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from breakdown import read_ply, key, near, VOX  # noqa: E402

S = int(os.environ.get("SLICE_SCALE", "3"))  # pixels per voxel


def png(path, w, h, rows):
    raw = b"".join(b"\x00" + bytes(r) for r in rows)
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def main():
    scene = sys.argv[1]
    z0, z1, x0, x1, y0, y1 = map(float, sys.argv[2:8])
    out, models = sys.argv[8], sys.argv[9:]
    band = lambda p: z0 <= p["z"] <= z1 and x0 <= p["x"] <= x1 and y0 <= p["y"] <= y1
    truth_pts = [p for p in read_ply(scene)]
    truth = {key(p) for p in truth_pts}
    nx, ny = int((x1 - x0) / VOX), int((y1 - y0) / VOX)
    gap = 6
    w, h = len(models) * (nx * S + gap) - gap, ny * S
    img = [[255] * (3 * w) for _ in range(h)]

    def put(panel, p, rgb):
        i, j = int((p["x"] - x0) / VOX), int((y1 - p["y"]) / VOX)
        if not (0 <= i < nx and 0 <= j < ny):
            return
        for dy in range(S):
            for dx in range(S):
                xx = panel * (nx * S + gap) + i * S + dx
                img[j * S + dy][3 * xx : 3 * xx + 3] = rgb

    for panel, path in enumerate(models):
        for p in truth_pts:
            if band(p):
                put(panel, p, (190, 190, 190))
        for p in read_ply(path):
            if band(p):
                put(panel, p, (0, 170, 0) if near(truth, key(p)) else (220, 0, 0))
    for panel in range(1, len(models)):  # separators
        for y in range(h):
            for xx in range(panel * (nx * S + gap) - gap, panel * (nx * S + gap)):
                img[y][3 * xx : 3 * xx + 3] = (0, 0, 0)
    png(out, w, h, img)


if __name__ == "__main__":
    main()
