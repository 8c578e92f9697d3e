#!/usr/bin/env python3
"""Upper bounds of what the sonar could add to (or take from) the cameras' model.

oracle.py SCENE.ply FUSED_DIR VISION_DIR [FLOOR_Z]
FUSED_DIR: serdp_fuse ... --voxels (voxels.csv, stats.json for the bounds); VISION_DIR: the same
input with --no-sonar (occupied.ply). Scored like fusion::EvaluateSurface (breakdown.py).
Oracles, each applied to the vision model:
  (a) add every truth voxel vision misses that the sonar observed (an arc cell of a return,
      sonar_occ > 0; "any": also voxels it only carved, sonar_free > 0), nothing false;
  (b) the same, only outside the floor band (FLOOR_Z - 0.02 .. FLOOR_Z + 0.03 m);
  (c) remove every vision false positive the sonar carved at least once (sonar_free > 0;
      "any": or lay on a return arc). Shadowed cells get no update and are not stored.
The added truth voxels are split by region and by what the cameras did there."""
import csv
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from breakdown import VOX, key, near, read_ply  # noqa: E402


def score(pred, truth):
    tp = sum(near(truth, k) for k in pred)
    fn = sum(not near(pred, k) for k in truth)
    return tp / (len(pred) + fn), tp / max(1, len(pred)), 1 - fn / max(1, len(truth))


def main():
    scene, fdir, vdir = sys.argv[1:4]
    floor = float(sys.argv[4]) if len(sys.argv) > 4 else -0.02
    b = json.load(open(os.path.join(fdir, "stats.json")))["bounds"]
    inside = lambda p: all(b[i] <= p[c] <= b[i + 3] for i, c in enumerate("xyz"))
    truth = {key(p) for p in read_ply(scene) if inside(p)}
    vision = {key(p) for p in read_ply(os.path.join(vdir, "occupied.ply")) if inside(p)}
    fused = {key(p) for p in read_ply(os.path.join(fdir, "occupied.ply")) if inside(p)}
    rows = {}
    with open(os.path.join(fdir, "voxels.csv")) as f:
        for r in csv.DictReader(f):
            p = {c: float(r[c]) for c in "xyz"}
            if inside(p):
                rows[key(p)] = r

    def region(k):
        z = (k[2] + 0.5) * VOX
        if math.hypot((k[0] + 0.5) * VOX - 0.1, (k[1] + 0.5) * VOX - 0.1) > 0.93:
            return "wall"
        if z < floor - 0.02:
            return "below-floor"
        return "floor" if z < floor + 0.03 else "above-floor"

    def camera(r):
        if r is None:
            return "no-evidence"
        if int(r["vision_occ"]) > 0:
            return "camera-hit"
        if int(r["vision_occluded"]) > 0:
            return "camera-occluded"
        return "camera-water" if int(r["vision_free"]) > 0 else "camera-unobserved"

    missed = [k for k in truth if not near(vision, k)]
    lit = lambda k: k in rows and int(rows[k]["sonar_occ"]) > 0
    seen = lambda k: k in rows and (int(rows[k]["sonar_occ"]) > 0 or int(rows[k]["sonar_free"]) > 0)
    fps = [k for k in vision if not near(truth, k)]
    carved = lambda k: k in rows and int(rows[k]["sonar_free"]) > 0
    print(f"truth {len(truth)}, vision {len(vision)} (FP {len(fps)}), truth voxels vision misses {len(missed)}")
    cases = [("vision", vision), ("fused", fused)]
    add_a = {k for k in missed if lit(k)}
    add_any = {k for k in missed if seen(k)}
    cases += [("(a) + truth on return arcs", vision | add_a), ("(a any) + truth seen by a ping", vision | add_any)]
    cases += [("(b) (a) outside the floor band", vision | {k for k in add_a if region(k) != "floor"})]
    cases += [("(b any)", vision | {k for k in add_any if region(k) != "floor"})]
    cases += [("(b') (a) above the floor only", vision | {k for k in add_a if region(k) == "above-floor"})]
    drop_c = {k for k in fps if carved(k)}
    drop_any = {k for k in fps if carved(k) or lit(k)}
    cases += [("(c) - FP carved", vision - drop_c), ("(c any) - FP carved or on an arc", vision - drop_any)]
    cases += [("(a)+(c)", (vision | add_a) - drop_c), ("(a any)+(c any)", (vision | add_any) - drop_any)]
    for name, m in cases:
        iou, prec, rec = score(m, truth)
        print(f"  {name:34s} IoU {iou:.4f}  P {prec:.3f}  R {rec:.3f}  voxels {len(m)}")
    split = {}
    for k in add_any:
        s = split.setdefault((region(k), camera(rows.get(k))), [0, 0])
        s[0 if lit(k) else 1] += 1
    print("truth voxels vision misses that a ping saw (region, cameras): on an arc / carved only")
    for s in sorted(split):
        print(f"  {s[0]:12s} {s[1]:18s} {split[s][0]:6d} {split[s][1]:6d}")
    split = {}
    for k in missed:
        if seen(k):
            continue
        split[(region(k), camera(rows.get(k)))] = split.get((region(k), camera(rows.get(k))), 0) + 1
    print("truth voxels vision misses that no ping saw:", sorted(split.items()))
    split = {}
    for k in fps:
        s = split.setdefault(region(k), [0, 0, 0])
        s[0 if carved(k) else 1 if lit(k) else 2] += 1
    print("vision FP by region: carved / on an arc only / no sonar evidence:", sorted(split.items()))


if __name__ == "__main__":
    main()
