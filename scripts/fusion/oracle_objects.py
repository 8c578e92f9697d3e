#!/usr/bin/env python3
"""Per-object upper bounds of what the sonar (or the turbid cameras) could add to a fused model.

oracle_objects.py DUMP_DIR CASE [BASE]
DUMP_DIR: what `SERDP_FUSION_DUMP=DIR test_fusion_sim_tank --gtest_also_run_disabled_tests
--gtest_filter='*DiagDumpForOracles*'` writes with the sixth pass's rules (objects.csv,
regions.csv, CASE_fused_voxels.csv, CASE_{fused,vision,sonar}_occ.csv; CASE = slam, slam_share,
t10, t25). Scored per object like fusion::EvaluateSurface in the test's
regions. Oracles on the fused model (BASE = fused, or vision):
  (a)  add every true voxel the model misses that lay on a sonar return arc (sonar_occ > 0);
  (c)  remove every false voxel the sonar carved (sonar_free > 0) or shadowed (an arc cell
       behind a nearer surface, sonar_shadowed > 0, or beyond its beam's first return,
       sonar_behind > 0): "any free/shadow evidence" (loose: a shadow is no evidence of water);
  (c0) the same, carved only;
  (d)  add the camera-hit voxels (vision_occ > 0) within one voxel of the truth (turbidity);
  (d') (d) plus: remove the false voxels the cameras saw only as water (vision_free > 0, no hit).
The added true voxels are split by face (object frame) and what the cameras did there."""
import csv
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from breakdown import VOX, near  # noqa: E402

# DefaultTankScene(): centre (x, y) and yaw of each object; floor z.
OBJ = {1: ("cinderblock", 0.30, 0.32, 25.0), 2: ("UXO", -0.22, 0.30, -60.0)}


def key(x, y, z):
    return (math.floor(x / VOX), math.floor(y / VOX), math.floor(z / VOX))


def centre(k):
    return tuple((k[i] + 0.5) * VOX for i in range(3))


def read_keys(path):
    with open(path) as f:
        return {key(float(r["x"]), float(r["y"]), float(r["z"])) for r in csv.DictReader(f)}


def score(pred, truth):
    tp = sum(near(truth, k) for k in pred)
    fn = sum(not near(pred, k) for k in truth)
    return tp / max(1, len(pred) + fn), tp, len(pred) - tp, fn


def face(obj, k, zmin, zmax):
    _, cx, cy, yaw = OBJ[obj]
    x, y, z = centre(k)
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    u, v = c * (x - cx) + s * (y - cy), -s * (x - cx) + c * (y - cy)
    if obj == 2:  # a cylinder along u lying on the floor
        mid = 0.5 * (zmin + zmax)
        if abs(u) > FACE_EXT[obj][0] - 0.015:
            return "end cap"
        return "upper half" if z >= mid else "under half"
    if z > zmax - 0.015:
        return "top"
    eu, ev = FACE_EXT[obj]
    if abs(u) < eu - 0.02 and abs(v) < ev - 0.02:
        return "hole walls"
    return "side %s%s" % ("+-"[u < 0] if eu - abs(u) < ev - abs(v) else "+-"[v < 0], "u" if eu - abs(u) < ev - abs(v) else "v")


FACE_EXT = {}


def main():
    d, case = sys.argv[1:3]
    base_name = sys.argv[3] if len(sys.argv) > 3 else "fused"
    truth_pts = {}
    with open(os.path.join(d, "objects.csv")) as f:
        for r in csv.DictReader(f):
            truth_pts.setdefault(int(r["obj"]), []).append((float(r["x"]), float(r["y"]), float(r["z"])))
    regions = {}
    with open(os.path.join(d, "regions.csv")) as f:
        for r in csv.DictReader(f):
            regions[int(r["obj"])] = [float(r[c]) for c in ("xmin", "ymin", "zmin", "xmax", "ymax", "zmax")]
    rows = {}
    with open(os.path.join(d, case + ("_voxels.csv" if case == "slam_share" else "_fused_voxels.csv"))) as f:
        for r in csv.DictReader(f):
            rows[key(float(r["x"]), float(r["y"]), float(r["z"]))] = {c: float(v) for c, v in r.items()}
    sonar_case = "gt" if case.startswith("t") else "slam"
    models = {n: read_keys(os.path.join(d, p)) for n, p in (
        ("fused", case + "_occ.csv" if case == "slam_share" else case + "_fused_occ.csv"),
        ("vision", ("slam" if case.startswith("slam") else case) + "_vision_occ.csv"),
        ("sonar", sonar_case + "_sonar_occ.csv"))}
    g = lambda k, c: rows[k][c] if k in rows else 0.0
    for obj, (name, cx, cy, yaw) in OBJ.items():
        b = regions[obj]
        inside = lambda k: all(b[i] <= centre(k)[i] <= b[i + 3] for i in range(3))
        truth = {key(*p) for p in truth_pts[obj]}
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        us = [abs(c * (p[0] - cx) + s * (p[1] - cy)) for p in truth_pts[obj]]
        vs = [abs(-s * (p[0] - cx) + c * (p[1] - cy)) for p in truth_pts[obj]]
        FACE_EXT[obj] = (max(us), max(vs))
        zmin, zmax = min(p[2] for p in truth_pts[obj]), max(p[2] for p in truth_pts[obj])
        m = {n: {k for k in s_ if inside(k)} for n, s_ in models.items()}
        sc = {n: score(s_, truth)[0] for n, s_ in m.items()}
        best = max(sc["vision"], sc["sonar"])
        print(f"{case} {name}: truth {len(truth)}; fused {sc['fused']:.4f} vision {sc['vision']:.4f} "
              f"sonar {sc['sonar']:.4f}; target max + 0.01 = {best + 0.01:.4f}, + 0.02 = {best + 0.02:.4f}")
        base = m[base_name]
        missed = [k for k in truth if not near(base, k)]
        fps = [k for k in base if not near(truth, k)]
        add_a = {k for k in missed if g(k, "sonar_occ") > 0}
        carved = lambda k: g(k, "sonar_free") > 0
        shadow = lambda k: carved(k) or g(k, "sonar_shadowed") > 0 or g(k, "sonar_behind") > 0
        drop_c = {k for k in fps if shadow(k)}
        drop_c0 = {k for k in fps if carved(k)}
        drop_cs = {k for k in fps if carved(k) or g(k, "sonar_shadowed") > 0}
        cam_hits = {k for k in rows if g(k, "vision_occ") > 0 and inside(k)}
        add_d = {k for k in cam_hits if near(truth, k)} - base
        water = {k for k in fps if g(k, "vision_free") > 0 and g(k, "vision_occ") == 0}
        cases = [(base_name, base), ("(a) + true on arcs", base | add_a), ("(c0) - FP carved", base - drop_c0),
                 ("(c1) - FP carved/arc shadowed", base - drop_cs),
                 ("(c) - FP carved/any shadow", base - drop_c), ("(a)+(c0)", (base | add_a) - drop_c0),
                 ("(a)+(c)", (base | add_a) - drop_c)]
        if case.startswith("t"):
            cases += [("(d) + true camera hits", base | add_d), ("(d') (d) - FP camera water", (base | add_d) - water),
                      ("(a)+(d)", base | add_a | add_d), ("(a)+(c)+(d')", ((base | add_a | add_d) - drop_c) - water)]
        for n, s_ in cases:
            iou, tp, fp, fn = score(s_, truth)
            print(f"  {n:28s} IoU {iou:.4f} ({iou - best:+.4f} vs max)  TP {tp} FP {fp} FN {fn}")
        print(f"  missed true voxels {len(missed)}: on an arc {len(add_a)}; FPs {len(fps)}: carved {len(drop_c0)}, "
              f"carved or arc shadowed {len(drop_cs)}, any {len(drop_c)}")
        split = {}
        for k in missed:
            cam = ("hit" if g(k, "vision_occ") > 0 else "occluded" if g(k, "vision_occluded") > 0
                   else "water" if g(k, "vision_free") > 0 else "unobserved")
            e = split.setdefault((face(obj, k, zmin, zmax), cam), [0, 0])
            e[0 if k in add_a else 1] += 1
        print("  missed true voxels by (face, cameras): on an arc / not")
        for f_ in sorted(split):
            print(f"    {f_[0]:11s} {f_[1]:10s} {split[f_][0]:5d} {split[f_][1]:5d}")
        split = {}
        for k in fps:
            src = ("camera hit" if g(k, "vision_occ") > 0 else "sonar only")
            e = split.setdefault((face(obj, k, zmin, zmax), src), [0, 0])
            e[0 if k in drop_c else 1] += 1
        print("  false voxels by (face, source): carved or shadowed / not")
        for f_ in sorted(split):
            print(f"    {f_[0]:11s} {f_[1]:10s} {split[f_][0]:5d} {split[f_][1]:5d}")
        if case.startswith("t"):
            cams = sorted(cam_hits)
            good = sum(near(truth, k) for k in cams)
            print(f"  camera hit voxels {len(cams)}, true {good}; not in {base_name} {len(add_d)} true")


if __name__ == "__main__":
    main()
