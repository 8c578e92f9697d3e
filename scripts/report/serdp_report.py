#!/usr/bin/env python3
"""The demo report as one HTML page, readable offline in any browser.

    serdp_report.py DEMO_OUT [-o DEMO_OUT/report.html] [--three /usr/share/javascript/three/three.min.js]

Reads what scripts/demo wrote (recorder summary, playback extract, SLAM trajectory + cloud,
serdp_eval numbers and plots, fusion models and stats, the fusion benchmark) and writes
report.html with every picture and model embedded, plus three.min.js and viewer3d.js beside it
(the only files the page loads). A stage whose outputs are missing is shown as such, in red.
Standard library only (Debian's python3, no pip).
"""
import argparse
import base64
import json
import math
import os
import shutil
import struct
import sys
import zlib
from html import escape

HERE = os.path.dirname(os.path.abspath(__file__))
THREE_DEFAULT = "/usr/share/javascript/three/three.min.js"

# Source labels of fusion/occupied.ply (docs/fusion.md) and the colours the page uses for them.
SOURCES = {1: ("sonar", (240, 140, 30)), 2: ("vision", (40, 120, 230)), 3: ("both", (40, 180, 80))}


# ----------------------------------------------------------------------------- inputs
def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def read_kv(path):
    """serdp_eval's text output: one `key value` per line -> {key: float or str}."""
    out = {}
    try:
        with open(path) as f:
            for line in f:
                parts = line.split(None, 1)
                if len(parts) != 2:
                    continue
                k, v = parts[0], parts[1].strip()
                try:
                    out[k] = float(v)
                except ValueError:
                    out[k] = v
    except OSError:
        return None
    return out


PLY_TYPES = {"char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
             "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I", "uint32": "I",
             "float": "f", "float32": "f", "double": "d", "float64": "d"}


def read_ply(path):
    """Vertex element of a binary little-endian (or ASCII) PLY -> (names, rows as tuples)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply") or end < 0:
        raise ValueError(path + ": not a PLY file")
    header = data[:end].decode("ascii", "replace").splitlines()
    body = data[end + len(b"end_header\n"):]
    fmt, count, names, types, in_vertex = None, 0, [], [], False
    for line in header:
        w = line.split()
        if not w:
            continue
        if w[0] == "format":
            fmt = w[1]
        elif w[0] == "element":
            in_vertex = w[1] == "vertex"
            if in_vertex:
                count = int(w[2])
        elif w[0] == "property" and in_vertex:
            if w[1] == "list":
                raise ValueError(path + ": list property in the vertex element")
            types.append(PLY_TYPES[w[1]])
            names.append(w[2])
    if fmt == "ascii":
        lines = body.decode("ascii").split("\n")[:count]
        rows = [tuple(float(x) for x in ln.split()[:len(names)]) for ln in lines]
    elif fmt == "binary_little_endian":
        st = struct.Struct("<" + "".join(types))
        need = st.size * count
        if len(body) < need:
            raise ValueError(path + ": truncated (%d of %d bytes)" % (len(body), need))
        rows = list(st.iter_unpack(body[:need]))
    else:
        raise ValueError(path + ": unsupported PLY format " + str(fmt))
    return names, rows


def read_tum(path):
    """TUM trajectory -> [(t, x, y, z, qx, qy, qz, qw)]."""
    out = []
    try:
        with open(path) as f:
            for line in f:
                w = line.split()
                if len(w) >= 8 and not line.startswith("#"):
                    out.append(tuple(float(x) for x in w[:8]))
    except OSError:
        return None
    return out


def quat_matrix(qx, qy, qz, qw):
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw) or 1.0
    x, y, z, w = qx / n, qy / n, qz / n, qw / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def in_frame_of(traj, t0):
    """Positions of `traj` in the frame of its pose nearest time t0 (where a SLAM run that
    starts at t0 puts its origin): p' = R0^T (p - c0)."""
    ref = min(traj, key=lambda r: abs(r[0] - t0))
    r, c = quat_matrix(*ref[4:8]), ref[1:4]
    return [tuple(sum(r[k][a] * (p[1 + k] - c[k]) for k in range(3)) for a in range(3)) for p in traj]


def subsample(rows, n_max):
    if len(rows) <= n_max:
        return rows
    step = len(rows) / float(n_max)
    return [rows[int(i * step)] for i in range(n_max)]


# ----------------------------------------------------------------------------- checks
class Check:
    """One key number against its target."""

    def __init__(self, stage, name, value, target, ok, source=""):
        # ok: True met, False not met, None shown for information (no target).
        self.stage, self.name, self.value, self.target, self.ok, self.source = stage, name, value, target, ok, source


def fmt_num(v, digits=3):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if abs(v) >= 1000 or v == int(v):
        return "%.0f" % v if abs(v - round(v)) < 1e-9 else "%.1f" % v
    return ("%." + str(digits) + "f") % v


def num(d, *keys):
    """d[k1][k2]... as a number, or None."""
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d if isinstance(d, (int, float)) and not isinstance(d, bool) else None


def recording_checks(rec):
    c = []
    if rec is None:
        return [Check("recording", "recorder summary", None, "present", False)]
    drops = rec.get("drops") or {}
    total_drops = sum(v for v in drops.values() if isinstance(v, (int, float)))
    c.append(Check("recording", "file finalized", bool(rec.get("finalized")), "yes", bool(rec.get("finalized"))))
    c.append(Check("recording", "capture drops (all reasons)", int(total_drops), "0", total_drops == 0,
                   "docs/recorder.md: no drop is silent; a lossless run drops none"))
    gaps = rec.get("sonar_gaps") or []
    c.append(Check("recording", "sonar gaps", len(gaps), "0", len(gaps) == 0))
    frames = rec.get("frames") or {}
    if frames:
        lo, hi = min(frames.values()), max(frames.values())
        c.append(Check("recording", "stereo frames (left / right)", " / ".join(str(v) for v in frames.values()),
                       "equal counts", lo == hi))
    return c


def playback_checks(rec, extract_counts, fans=None):
    if extract_counts is None:
        return [Check("playback", "extracted frames", None, "present", False)]
    frames = (rec or {}).get("frames") or {}
    c = []
    pings = (rec or {}).get("pings")
    if fans is not None and pings is not None:
        c.append(Check("playback", "sonar fan images", fans, "= recorded pings (%d)" % pings, fans == pings))
    for role, n in sorted(extract_counts.items()):
        want = frames.get(role)
        c.append(Check("playback", "extracted %s frames" % role, n,
                       "= recorded (%s)" % want if want is not None else "> 0",
                       n == want if want is not None else n > 0))
    return c


def slam_checks(se3, sim3, radius):
    if se3 is None:
        return [Check("slam", "SE(3) ATE", None, "present", False, "lsd_slam_cli or serdp_eval failed")]
    c = []
    rmse = se3.get("rmse")
    if isinstance(rmse, float):
        bound = 0.015 * radius
        c.append(Check("slam", "ATE rmse, SE(3) [m]", rmse, "< %.4f (1.5 %% of the %.2f m radius)" % (bound, radius),
                       rmse < bound, "tests/lsdslam/system_test.cpp: ATE < 1.5 % of the orbit radius"))
    scale = (sim3 or {}).get("scale")
    if isinstance(scale, float):
        c.append(Check("slam", "Sim(3) scale (1 = metric)", scale, "within 2 % of 1", abs(scale - 1) < 0.02,
                       "stereo is metric: a scale error shows a baseline or calibration fault"))
    return c


def fusion_checks(fused, vision, sonar, bench, rec=None, rec_vision=None):
    """Issue 20's rows the demo measures (docs/fusion.md): the orbit's fused model against each
    sensor alone, scene-wide, and the recorder's .mov against its vision alone."""
    if fused is None:
        return [Check("fusion", "fusion stats", None, "present", False, "serdp_fuse failed")]
    c = []
    src = "tests/fusion/serdp_fuse_test.cpp (scene-wide: the floor and walls count)"
    f, v = num(fused, "iou"), num(vision, "iou")
    if f is not None and v is not None:
        c.append(Check("fusion", "IoU fused vs vision alone", "%s vs %s" % (fmt_num(f), fmt_num(v)),
                       "fused >= vision + 0.02", f >= v + 0.02,
                       "issue 20, demo orbit: the sonar adds what the cameras miss (docs/fusion.md)"))
    for key, label in (("iou", "IoU"), ("precision", "precision")):
        f, so = num(fused, key), num(sonar, key)
        if f is not None and so is not None:
            c.append(Check("fusion", "%s fused vs sonar alone" % label, "%s vs %s" % (fmt_num(f), fmt_num(so)),
                           "fused > sonar", f > so, src + ": never worse than the better sensor"))
    f, v = num(fused, "recall"), num(vision, "recall")
    if f is not None and v is not None:
        c.append(Check("fusion", "recall fused vs vision alone", "%s vs %s" % (fmt_num(f), fmt_num(v)),
                       "fused > vision + 0.01", f > v + 0.01, src + ": the sonar adds surface"))
    f, v = num(rec, "iou"), num(rec_vision, "iou")
    if f is not None and v is not None:
        c.append(Check("fusion", "recording: IoU fused vs vision alone", "%s vs %s" % (fmt_num(f), fmt_num(v)),
                       "fused >= vision", f >= v,
                       "issue 20: serdp_fuse rec.mov, the recorder's default --sim (its sonar sees the cameras' tank)"))
    npose = num(fused, "pings_without_pose")
    if npose is not None:
        c.append(Check("fusion", "pings without a pose", int(npose), "0", npose == 0))
    if bench is not None:
        for key, what in (("pings_per_s_parallel", "fusion rate [pings/s]"),
                          ("pings_per_s_parallel_with_camera_surface", "fusion rate with a camera surface [pings/s]")):
            rate = num(bench, key)
            if rate is not None:
                c.append(Check("fusion", what, rate, ">= 40 (the sonar's rate)", rate >= 40,
                               "serdp_fuse --bench, 512 beams x 703 ranges: keeps up with the sonar"))
    return c


# ----------------------------------------------------------------------------- pictures
def png_bytes(width, height, rgb):
    """RGB bytes (row-major) -> PNG file bytes."""
    raw = b"".join(b"\x00" + bytes(rgb[y * width * 3:(y + 1) * width * 3]) for y in range(height))

    def chunk(tag, payload):
        return struct.pack(">I", len(payload)) + tag + payload + struct.pack(">I", zlib.crc32(tag + payload))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def projection_png(layers, bounds, axes, px_per_m, background=(250, 250, 250)):
    """Orthographic view of point layers [(points [(x,y,z)], rgb or [rgb], square px, use depth)].

    axes = (i, j, k): image right = axis i, image up = axis j; with use depth, the point with the
    larger k wins a pixel (a top view with k = z shows the highest voxel of each column). Later
    layers draw over earlier ones; each point is a square of `square` pixels."""
    i, j, k = axes
    lo, hi = bounds
    w = max(8, int(math.ceil((hi[i] - lo[i]) * px_per_m)))
    h = max(8, int(math.ceil((hi[j] - lo[j]) * px_per_m)))
    rgb = bytearray(bytes(background) * (w * h))
    for pts, colour, square, use_depth in layers:
        per_point = not isinstance(colour, tuple)
        sq = max(1, int(square))
        order = sorted(range(len(pts)), key=lambda n: pts[n][k]) if use_depth else range(len(pts))
        for n in order:
            p = pts[n]
            u0 = int((p[i] - lo[i]) * px_per_m) - sq // 2
            v0 = h - 1 - int((p[j] - lo[j]) * px_per_m) - sq // 2
            px = bytes(colour[n] if per_point else colour)
            for v in range(max(0, v0), min(h, v0 + sq)):
                a0, a1 = max(0, u0), min(w, u0 + sq)
                if a1 > a0:
                    rgb[3 * (v * w + a0):3 * (v * w + a1)] = px * (a1 - a0)
    return w, h, png_bytes(w, h, rgb)


def data_uri(png, mime="image/png"):
    return "data:%s;base64,%s" % (mime, base64.b64encode(png).decode("ascii"))


def file_uri(path):
    try:
        with open(path, "rb") as f:
            return data_uri(f.read(), "image/png" if path.endswith(".png") else "image/jpeg")
    except OSError:
        return None


def f32_b64(values):
    return base64.b64encode(struct.pack("<%df" % len(values), *values)).decode("ascii")


def u8_b64(values):
    return base64.b64encode(bytes(values)).decode("ascii")


# ----------------------------------------------------------------------------- models
def voxel_model(path, n_max):
    """occupied.ply -> (points [(x,y,z)], sources [1..3]), subsampled to n_max."""
    names, rows = read_ply(path)
    ix, iy, iz = names.index("x"), names.index("y"), names.index("z")
    isrc = names.index("source") if "source" in names else None
    rows = subsample(rows, n_max)
    return [(r[ix], r[iy], r[iz]) for r in rows], [int(r[isrc]) if isrc is not None else 2 for r in rows]


def cloud_model(path, n_max):
    names, rows = read_ply(path)
    ix, iy, iz = names.index("x"), names.index("y"), names.index("z")
    ii = names.index("intensity") if "intensity" in names else None
    rows = subsample(rows, n_max)
    pts = [(r[ix], r[iy], r[iz]) for r in rows]
    grey = [max(0, min(255, int(r[ii]))) if ii is not None else 200 for r in rows]
    return pts, grey


def layer_json(name, pts, rgb, size, kind="points", visible=True):
    flat = [c for p in pts for c in p]
    col = [c for x in rgb for c in x]
    return {"name": name, "kind": kind, "size": size, "visible": visible, "positions": f32_b64(flat),
            "colors": u8_b64(col)}


def bounds_of(pts, pad=0.0):
    lo = [min(p[a] for p in pts) - pad for a in range(3)]
    hi = [max(p[a] for p in pts) + pad for a in range(3)]
    return lo, hi


def comparison_pictures(models, scene_pts, voxel_m):
    """Top and side views of the fused and the vision-alone model, coloured by source, over the
    true scene (grey), and a top view of where they differ.

    models: {"fused": (points, sources), "vision alone": (...)}. Returns [(caption, data uri)]."""
    allpts = [p for pts, _ in models.values() for p in pts]
    if not allpts:
        return []
    lo, hi = bounds_of(allpts, 2 * voxel_m)
    px = 420.0 / max(hi[0] - lo[0], 1e-3)
    sq = max(2, int(math.ceil(voxel_m * px)))
    truth = [p for p in scene_pts if all(lo[a] <= p[a] <= hi[a] for a in range(3))] if scene_pts else []
    grey = (200, 200, 200)
    # Top views show what stands on the floor: the floor (the most common height of the true
    # scene, else the model's low end) would cover every object.
    zs = sorted(p[2] for p in (truth or allpts))
    if truth:
        bins = {}
        for z in zs:
            bins[int(round(z / voxel_m))] = bins.get(int(round(z / voxel_m)), 0) + 1
        floor = max(bins, key=bins.get) * voxel_m
    else:
        floor = zs[len(zs) // 20]
    above = floor + 2.5 * voxel_m
    up = lambda pts: [p for p in pts if p[2] > above]  # noqa: E731
    truth_up = up(truth)
    out = []
    for title in ("fused", "vision alone"):
        if title not in models:
            continue
        pts, src = models[title]
        cols = [SOURCES.get(s, ("?", (120, 120, 120)))[1] for s in src]
        keep = [n for n, p in enumerate(pts) if p[2] > above]
        _, _, png = projection_png([(truth_up, grey, sq, False), ([pts[n] for n in keep], [cols[n] for n in keep], sq,
                                                                  True)], (lo, hi), (0, 1, 2), px)
        out.append(("%s: top view above the floor (z > %.2f m; x right, y up)" % (title, above), data_uri(png)))
        # Side view from -y: the nearest voxel of each row wins (depth = -y).
        near = [(p[0], p[2], -p[1]) for p in pts]
        tside = [(p[0], p[2], -p[1]) for p in truth]
        blo, bhi = (lo[0], lo[2], -hi[1]), (hi[0], hi[2], -lo[1])
        _, _, png = projection_png([(tside, grey, 1, False), (near, cols, sq, True)], (blo, bhi), (0, 1, 2), px)
        out.append(("%s: side view (x right, z up)" % title, data_uri(png)))
    if "fused" in models and "vision alone" in models:
        key = lambda p: tuple(int(round(c / voxel_m)) for c in p)  # noqa: E731
        f = {key(p): p for p in up(models["fused"][0])}
        v = {key(p): p for p in up(models["vision alone"][0])}
        layers = [(truth_up, grey, sq, False),
                  ([f[q] for q in f if q in v], (120, 120, 120), sq, True),
                  ([v[q] for q in v if q not in f], (220, 40, 40), sq, True),
                  ([f[q] for q in f if q not in v], (240, 140, 30), sq, True)]
        _, _, png = projection_png(layers, (lo, hi), (0, 1, 2), px)
        out.append(("difference, top view above the floor: in both (dark grey), added by fusion (orange), removed by "
                    "fusion (red); true scene light grey",
                    data_uri(png)))
    return out


# ----------------------------------------------------------------------------- page
CSS = """
body{font:15px/1.45 system-ui,sans-serif;margin:0 auto;max-width:1180px;padding:16px 22px;color:#1c1c1c}
h1{font-size:24px;margin:4px 0} h2{font-size:19px;margin:26px 0 8px;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:6px 0} td,th{padding:3px 10px;border-bottom:1px solid #eee;text-align:left}
td.v{font-variant-numeric:tabular-nums;text-align:right}
tr.pass td.r{background:#d7f5dc;color:#11621f;font-weight:600} tr.fail td.r{background:#fcd9d6;color:#9b1c12;font-weight:600}
.src{color:#666;font-size:12px} .row{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}
figure{margin:0} figcaption{font-size:13px;color:#444} img{max-width:100%;border:1px solid #ccc}
.view{width:100%;height:460px;border:1px solid #bbb;background:#101418;position:relative}
.verdict{display:inline-block;padding:4px 12px;border-radius:4px;font-weight:700}
.verdict.pass{background:#d7f5dc;color:#11621f} .verdict.fail{background:#fcd9d6;color:#9b1c12}
.legend span{display:inline-block;width:12px;height:12px;margin:0 4px 0 12px;vertical-align:-1px}
#status{font-size:12px;color:#666} pre{background:#f6f6f6;padding:8px;overflow:auto;font-size:12px}
"""


def checks_table(checks):
    rows = []
    for c in checks:
        cls = "info" if c.ok is None else "pass" if c.ok else "fail"
        value = c.value if isinstance(c.value, str) else fmt_num(c.value)
        rows.append('<tr class="%s"><td>%s</td><td class="v">%s</td><td>%s</td><td class="r">%s</td>'
                    '<td class="src">%s</td></tr>' % (cls, escape(c.name), escape(value), escape(c.target),
                                                     {"info": "", "pass": "pass", "fail": "FAIL"}[cls],
                                                     escape(c.source)))
    return ('<table><tr><th>measure</th><th>value</th><th>target</th><th></th><th>why this target</th></tr>%s'
            '</table>' % "".join(rows))


def summary_table(stages):
    rows = []
    for title, _, all_checks in stages:
        checks = [c for c in all_checks if c.ok is not None]
        ok = sum(1 for c in checks if c.ok)
        failed = [c.name for c in checks if not c.ok]
        rows.append('<tr class="%s"><td>%s</td><td class="v">%d of %d</td><td class="r">%s</td><td class="src">%s</td>'
                    '</tr>' % ("pass" if not failed else "fail", escape(title), ok, len(checks),
                               "pass" if not failed else "FAIL", escape(", ".join(failed))))
    return '<table><tr><th>stage</th><th>targets met</th><th></th><th>failed</th></tr>%s</table>' % "".join(rows)


def figure(uri, caption, width=None):
    if not uri:
        return '<p class="src">missing: %s</p>' % escape(caption)
    style = ' style="width:%dpx"' % width if width else ""
    return '<figure%s><img src="%s" alt="%s"><figcaption>%s</figcaption></figure>' % (
        style, uri, escape(caption), escape(caption))


def first_file(folder, ext=".png", index=0):
    try:
        names = sorted(n for n in os.listdir(folder) if n.endswith(ext))
    except OSError:
        return None
    if not names:
        return None
    return os.path.join(folder, names[min(index, len(names) - 1)])


def count_files(folder, ext=".png"):
    try:
        return sum(1 for n in os.listdir(folder) if n.endswith(ext))
    except OSError:
        return None


def build(demo, out_html, three_path, max_points):
    j = lambda *p: os.path.join(demo, *p)  # noqa: E731
    rec = read_json(j("recorder_summary.json"))
    extract = None
    if os.path.isdir(j("extract")):
        extract = {r: count_files(j("extract", r)) for r in ("left", "right", "cam0") if os.path.isdir(j("extract", r))}
    se3, sim3 = read_kv(j("ate_se3.txt")), read_kv(j("ate_sim3.txt"))
    fused, vision, sonar, rec_fused, rec_vision = (
        read_json(j(d, "stats.json")) for d in ("fusion", "fusion_vision", "fusion_sonar", "fusion_rec", "fusion_rec_vision"))
    bench = read_json(j("fusion_bench.json"))
    radius = 0.75
    meta = read_json(j("report_meta.json")) or {}
    radius = float(meta.get("orbit_radius_m", radius))

    stages = [("1. Recording", "serdp_recorder --sim: stereo cameras + sonar through the real protocol, one .mov",
               recording_checks(rec)),
              ("2. Playback", "serdp_player --info / --extract --sonar-png", playback_checks(rec, extract, count_files(j("extract", "sonar")))),
              ("3. Stereo SLAM", "lsd_slam_cli on the recording, scored by serdp_eval against ground truth",
               slam_checks(se3, sim3, radius)),
              ("4. Fusion", "serdp_fuse: sonar + vision occupancy on a simulated orbit of the tank",
               fusion_checks(fused, vision, sonar, bench, rec_fused, rec_vision))]
    allc = [c for _, _, cs in stages for c in cs if c.ok is not None]
    n_ok = sum(1 for c in allc if c.ok)

    # 3D layers: the SLAM view (recording) and the fusion view (its own data set and world).
    views = {}
    slam_layers = []
    if os.path.exists(j("slam", "cloud.ply")):
        pts, grey = cloud_model(j("slam", "cloud.ply"), max_points)
        slam_layers.append(layer_json("SLAM cloud", pts, [(g, g, g) for g in grey], 2))
    est, gt = read_tum(j("slam", "trajectory.tum")), read_tum(j("rec.groundtruth.tum"))
    if est:
        slam_layers.append(layer_json("SLAM trajectory", [p[1:4] for p in est], [(255, 80, 60)] * len(est), 1, "line"))
    if gt:
        # In the SLAM's frame (its first camera pose) so that both paths share the view.
        pts = in_frame_of(gt, est[0][0]) if est else [p[1:4] for p in gt]
        slam_layers.append(layer_json("ground truth", pts, [(90, 220, 255)] * len(gt), 1, "line"))
    if slam_layers:
        views["slam"] = {"layers": slam_layers, "up": "-y"}
    fusion_layers = []
    models = []
    for title, d, vis in (("fused", "fusion", True), ("vision alone", "fusion_vision", False),
                          ("sonar alone", "fusion_sonar", False)):
        if os.path.exists(j(d, "occupied.ply")):
            pts, src = voxel_model(j(d, "occupied.ply"), max_points)
            models.append((title, pts, src))
            fusion_layers.append(layer_json("%s model" % title, pts, [SOURCES.get(s, ("", (128, 128, 128)))[1]
                                                                     for s in src], 3, visible=vis))
    if fusion_layers:
        views["fusion"] = {"layers": fusion_layers, "up": "z"}
    scene_pts = []
    if os.path.exists(j("sim", "scene.ply")) and models:
        pts, _ = cloud_model(j("sim", "scene.ply"), 400000)
        scene_pts = pts
    voxel_m = num(fused, "voxel_m") or 0.01
    comparison = comparison_pictures({t: (p, s) for t, p, s in models}, scene_pts, voxel_m)

    h = ['<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>serdp demo report</title>',
         '<style>%s</style></head><body>' % CSS,
         '<h1>serdp demo: the simulated tank end to end</h1>',
         '<p>%s <span class="verdict %s">%d of %d targets met</span> <span id="status" data-state="loading">'
         'loading the 3D views...</span></p>' % (escape(meta.get("generated", "")), "pass" if n_ok == len(allc)
                                                  else "fail", n_ok, len(allc)),
         '<h2>Summary</h2>', summary_table(stages)]
    for title, what, checks in stages:
        h.append('<h2 id="stage-%s">%s</h2><p>%s</p>' % (title[0], escape(title), escape(what)))
        h.append(checks_table(checks))
        if title.startswith("1."):
            left = first_file(j("extract", "left"), index=10**9)
            right = left.replace(os.sep + "left" + os.sep, os.sep + "right" + os.sep) if left else None
            fan = first_file(j("extract", "sonar"), index=10**9)
            h.append('<div class="row">%s%s%s</div>' % (
                figure(file_uri(left) if left else None, "left camera, last frame", 360),
                figure(file_uri(right) if right else None, "right camera, same pair", 360),
                figure(file_uri(fan) if fan else None, "sonar fan, last ping (range rings in m, bearings in deg)",
                       300)))
        if title.startswith("3."):
            figs = []
            for name in ("xy", "xz", "yz", "ate", "error", "errors", "translation"):
                pth = j("plots", name + ".png")
                if os.path.exists(pth):
                    figs.append(figure(file_uri(pth), "plots/%s.png" % name, 540))
            for pth in sorted(os.listdir(j("plots"))) if os.path.isdir(j("plots")) else []:
                if pth.endswith(".png") and pth[:-4] not in ("xy", "xz", "yz", "ate", "error", "errors",
                                                              "translation"):
                    figs.append(figure(file_uri(j("plots", pth)), "plots/" + pth, 540))
            h.append('<div class="row">%s</div>' % "".join(figs) if figs else '<p class="src">no plots</p>')
            if "slam" in views:
                h.append('<p>The SLAM cloud (grey), its trajectory (red) and the ground truth (cyan, in the frame of the first camera pose, where the SLAM starts; no alignment). Drag to orbit, '
                         'right-drag or shift-drag to pan, wheel to zoom.</p><div class="view" id="view-slam"></div>')
        if title.startswith("4."):
            if "fusion" in views:
                h.append('<p>The fused model, voxels coloured by the sensor that made them:<span class="legend">'
                         '%s</span>. Toggle the vision-alone and sonar-alone models under the view.</p>'
                         '<div class="view" id="view-fusion"></div>' % "".join(
                             '<span style="background:rgb%s"></span>%s' % (str(c), n) for n, c in SOURCES.values()))
            if comparison:
                h.append('<h3>Fused vs vision alone</h3><p>Both models over the true scene (light grey), voxels '
                         'coloured by source as above; the last picture shows where they differ.</p>'
                         '<div class="row">')
                for caption, uri in comparison:
                    h.append(figure(uri, caption, 420))
                h.append('</div>')
            if fused:
                h.append('<details><summary>fusion stats.json</summary><pre>%s</pre></details>' %
                         escape(json.dumps(fused, indent=1)))
    h.append('<h2>Files</h2><p>Everything above is in <code>%s</code>: report.md, rec.mov, slam/, plots/, fusion/'
             '.</p>' % escape(os.path.abspath(demo)))
    h.append('<script src="three.min.js"></script><script src="viewer3d.js"></script>')
    h.append('<script>window.SERDP_VIEWS = %s;</script>' % json.dumps(views))
    h.append('<script>SerdpReport.start(window.SERDP_VIEWS);</script></body></html>')

    out_dir = os.path.dirname(os.path.abspath(out_html))
    os.makedirs(out_dir, exist_ok=True)
    if views:
        shutil.copyfile(three_path, os.path.join(out_dir, "three.min.js"))
    shutil.copyfile(os.path.join(HERE, "viewer3d.js"), os.path.join(out_dir, "viewer3d.js"))
    with open(out_html, "w") as f:
        f.write("\n".join(h))
    return n_ok, len(allc), allc


def main(argv):
    ap = argparse.ArgumentParser(description="serdp demo report as one HTML page")
    ap.add_argument("demo", help="the demo's output folder (scripts/demo)")
    ap.add_argument("-o", "--output", help="report file (default DEMO/report.html)")
    ap.add_argument("--three", default=THREE_DEFAULT, help="three.min.js (Debian libjs-three)")
    ap.add_argument("--max-points", type=int, default=150000, help="points per 3D layer at most")
    a = ap.parse_args(argv)
    if not os.path.isdir(a.demo):
        print("serdp_report: %s: no such folder" % a.demo, file=sys.stderr)
        return 66
    if not os.path.exists(a.three):
        print("serdp_report: %s missing (install libjs-three)" % a.three, file=sys.stderr)
        return 66
    out = a.output or os.path.join(a.demo, "report.html")
    try:
        ok, total, checks = build(a.demo, out, a.three, a.max_points)
    except (OSError, ValueError) as e:
        print("serdp_report: %s" % e, file=sys.stderr)
        return 65
    failed = [c.name for c in checks if not c.ok]
    print("report %s: %d of %d targets met%s" % (out, ok, total, (" (failed: %s)" % ", ".join(failed))
                                                  if failed else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
