#!/usr/bin/env python3
"""Where fused and vision-alone models differ, and whether it costs or gains IoU.

breakdown.py SCENE.ply BOUNDS_FROM_STATS.json FUSED/occupied.ply VISION/occupied.ply [FLOOR_Z]
Scores like fusion::EvaluateSurface (a predicted voxel is TP when a true voxel lies within one
voxel; a true voxel is missed when no predicted voxel does) and splits the voxels occupied by
only one of the two models by region (below floor, floor, objects, wall, other) and by the
fused voxel's source (1 sonar, 2 vision, 3 both)."""
import json
import math
import struct
import sys

VOX = 0.01


def read_ply(path):
    with open(path, "rb") as f:
        props, n = [], 0
        while True:
            line = f.readline().decode().strip()
            if line.startswith("element vertex"):
                n = int(line.split()[2])
            elif line.startswith("property"):
                props.append(line.split()[1:])
            elif line == "end_header":
                break
        fmt = "<" + "".join({"float": "f", "uchar": "B", "int": "i", "double": "d"}[t] for t, _ in props)
        size = struct.calcsize(fmt)
        names = [p for _, p in props]
        data = f.read(n * size)
        return [dict(zip(names, struct.unpack_from(fmt, data, i * size))) for i in range(n)]


def key(p):
    return (math.floor(p["x"] / VOX), math.floor(p["y"] / VOX), math.floor(p["z"] / VOX))


def near(s, k):
    x, y, z = k
    return any((x + a, y + b, z + c) in s for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1))


def main():
    scene, stats, fused_p, vision_p = sys.argv[1:5]
    floor = float(sys.argv[5]) if len(sys.argv) > 5 else -0.02
    b = json.load(open(stats))["bounds"]
    inside = lambda p: all(b[i] <= p[c] <= b[i + 3] for i, c in enumerate("xyz"))
    truth = {key(p) for p in read_ply(scene) if inside(p)}
    fused = {key(p): p for p in read_ply(fused_p) if inside(p)}
    vision = {key(p): p for p in read_ply(vision_p) if inside(p)}

    def region(k):
        z = (k[2] + 0.5) * VOX
        r = math.hypot((k[0] + 0.5) * VOX - 0.1, (k[1] + 0.5) * VOX - 0.1)
        if r > 0.93:
            return "wall"
        if z < floor - 0.02:
            return "below-floor"
        if z < floor + 0.03:
            return "floor"
        return "above-floor"

    for name, m in (("fused", fused), ("vision", vision)):
        tp = sum(near(truth, k) for k in m)
        fn = sum(not near(m, k) for k in truth)
        print(f"{name}: TP {tp} FP {len(m) - tp} FN {fn} IoU {tp / (len(m) + fn):.4f}")
    rows = {}
    for k, p in fused.items():
        if k in vision:
            continue
        t = near(truth, k)
        key2 = ("fused-only", region(k), p.get("source", 0))
        rows.setdefault(key2, [0, 0])[0 if t else 1] += 1
    for k, p in vision.items():
        if k in fused:
            continue
        t = near(truth, k)
        key2 = ("vision-only", region(k), 0)
        rows.setdefault(key2, [0, 0])[0 if t else 1] += 1
    print("voxels occupied in one model only: (set, region, fused source) TP FP")
    for k in sorted(rows):
        print(f"  {k[0]:11s} {k[1]:12s} src {k[2]}  TP {rows[k][0]:6d} FP {rows[k][1]:6d}")
    # Truth voxels missed by one model only.
    gained = lost = 0
    lost_by_region, gained_by_region = {}, {}
    for k in truth:
        f, v = near(fused, k), near(vision, k)
        if f and not v:
            gained_by_region[region(k)] = gained_by_region.get(region(k), 0) + 1
        if v and not f:
            lost_by_region[region(k)] = lost_by_region.get(region(k), 0) + 1
    print("true voxels covered by fused only:", gained_by_region)
    print("true voxels covered by vision only:", lost_by_region)


if __name__ == "__main__":
    main()
