#!/usr/bin/env python3
"""report/generator: the report's logic (scripts/report/serdp_report.py) on small made-up inputs."""
import json
import os
import shutil
import struct
import sys
import tempfile
import unittest
import zlib

SRC = os.environ.get("SERDP_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(SRC, "scripts", "report"))
import serdp_report as R  # noqa: E402


def write_ply(path, props, rows):
    fmt = "".join(R.PLY_TYPES[t] for t, _ in props)
    with open(path, "wb") as f:
        f.write(("ply\nformat binary_little_endian 1.0\nelement vertex %d\n" % len(rows) +
                 "".join("property %s %s\n" % p for p in props) + "end_header\n").encode())
        for r in rows:
            f.write(struct.pack("<" + fmt, *r))


def png_size_and_pixels(data):
    """Minimal PNG reader for what png_bytes writes (8-bit RGB, filter 0)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w, h = 8, b"", 0, 0
    while pos < len(data):
        n, tag = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        crc = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])[0]
        assert crc == zlib.crc32(tag + body), tag
        if tag == b"IHDR":
            w, h = struct.unpack(">II", body[:8])
        elif tag == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    rows = [raw[y * (3 * w + 1) + 1:(y + 1) * (3 * w + 1)] for y in range(h)]
    return w, h, rows


class Generator(unittest.TestCase):
    def setUp(self):
        base = os.environ.get("SERDP_TEST_TMP")
        if base:
            os.makedirs(base, exist_ok=True)
        self.dir = tempfile.mkdtemp(dir=base)

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def test_ply_round_trip_binary_and_ascii(self):
        p = os.path.join(self.dir, "v.ply")
        props = [("float", "x"), ("float", "y"), ("float", "z"), ("uchar", "source"), ("float", "log_odds")]
        write_ply(p, props, [(1.0, 2.0, 3.0, 2, 0.5), (-1.0, 0.25, 7.0, 3, 1.5)])
        names, rows = R.read_ply(p)
        self.assertEqual(names, ["x", "y", "z", "source", "log_odds"])
        self.assertEqual(rows, [(1.0, 2.0, 3.0, 2, 0.5), (-1.0, 0.25, 7.0, 3, 1.5)])
        with open(p, "wb") as f:
            f.write(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                    b"property float z\nend_header\n0.5 1 2\n")
        self.assertEqual(R.read_ply(p)[1], [(0.5, 1.0, 2.0)])
        with open(p, "wb") as f:
            f.write(b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nend_header\n1234")
        with self.assertRaises(ValueError):
            R.read_ply(p)

    def test_png_is_valid_and_draws_where_told(self):
        w, h, png = R.projection_png([([(0.0, 0.0, 0.0), (0.95, 0.95, 1.0)], (255, 0, 0), 1, True)],
                                     ([0, 0, 0], [1, 1, 1]), (0, 1, 2), 20.0)
        self.assertEqual((w, h), (20, 20))
        pw, ph, rows = png_size_and_pixels(png)
        self.assertEqual((pw, ph), (20, 20))
        self.assertEqual(rows[19][0:3], b"\xff\x00\x00")  # (0, 0) bottom left
        self.assertEqual(rows[0][57:60], b"\xff\x00\x00")  # (0.95, 0.95) top right
        self.assertEqual(rows[10][30:33], b"\xfa\xfa\xfa")  # background elsewhere
        # Depth: the higher point wins its pixel whatever the order; squares of 3 px.
        _, _, png = R.projection_png([([(0.5, 0.5, 1.0), (0.5, 0.5, 0.0)], [(0, 255, 0), (0, 0, 255)], 3, True)],
                                     ([0, 0, 0], [1, 1, 1]), (0, 1, 2), 20.0)
        _, _, rows = png_size_and_pixels(png)
        for v in (8, 9, 10):
            self.assertEqual(rows[v][27:36], b"\x00\xff\x00" * 3, v)
        self.assertEqual(rows[11][30:33], b"\xfa\xfa\xfa")

    def test_targets_pass_and_fail(self):
        ok = R.slam_checks({"rmse": 0.005}, {"scale": 1.004}, 0.75)
        self.assertTrue(all(c.ok for c in ok))
        bad = R.slam_checks({"rmse": 0.02}, {"scale": 0.95}, 0.75)
        self.assertEqual([c.ok for c in bad], [False, False])
        self.assertFalse(R.slam_checks(None, None, 0.75)[0].ok)
        rec = {"finalized": True, "drops": {"queue_full": 0}, "sonar_gaps": [], "frames": {"left": 45, "right": 45}}
        self.assertTrue(all(c.ok for c in R.recording_checks(rec)))
        rec["drops"]["queue_full"] = 2
        self.assertEqual([c.name for c in R.recording_checks(rec) if not c.ok], ["capture drops (all reasons)"])
        self.assertTrue(all(c.ok for c in R.playback_checks(rec, {"left": 45, "right": 45})))
        self.assertFalse(all(c.ok for c in R.playback_checks(rec, {"left": 45, "right": 44})))
        # Issue 20's rows: fused >= vision + 0.02 and above the sonar; the recording's fused >= its vision.
        f = R.fusion_checks({"iou": 0.76, "precision": 0.80, "recall": 0.88, "pings_without_pose": 0},
                            {"iou": 0.725, "recall": 0.86}, {"iou": 0.60, "precision": 0.65},
                            {"pings_per_s_parallel": 55.0}, {"iou": 0.727}, {"iou": 0.70})
        self.assertEqual([c.ok for c in f], [True, True, True, True, True, True, True], [(c.name, c.ok) for c in f])
        f = R.fusion_checks({"iou": 0.74, "precision": 0.6, "recall": 0.865, "pings_without_pose": 3},
                            {"iou": 0.725, "recall": 0.86}, {"iou": 0.75, "precision": 0.65},
                            {"pings_per_s_parallel": 20.0}, {"iou": 0.69}, {"iou": 0.70})
        self.assertEqual([c.ok for c in f], [False, False, False, False, False, False, False],
                         [(c.name, c.ok) for c in f])
        # Without the recording's stats there is no recording row.
        self.assertEqual(len(R.fusion_checks({"iou": 0.76}, {"iou": 0.72}, None, None)), 1)

    def test_report_of_a_partial_run_says_what_is_missing(self):
        d = os.path.join(self.dir, "demo")
        os.makedirs(os.path.join(d, "fusion"))
        write_ply(os.path.join(d, "fusion", "occupied.ply"),
                  [("float", "x"), ("float", "y"), ("float", "z"), ("uchar", "source")],
                  [(0.1 * i, 0.05 * i, 0.0, 1 + i % 3) for i in range(30)])
        with open(os.path.join(d, "fusion", "stats.json"), "w") as f:
            json.dump({"iou": 0.4, "pings_without_pose": 0}, f)
        three = os.path.join(self.dir, "three.min.js")
        with open(three, "w") as f:
            f.write("window.THREE = {};")
        out = os.path.join(d, "report.html")
        ok, total, checks = R.build(d, out, three, 1000)
        self.assertLess(ok, total)
        failed = [c.name for c in checks if not c.ok]
        self.assertIn("recorder summary", failed)
        self.assertIn("SE(3) ATE", failed)
        with open(out) as f:
            html = f.read()
        self.assertIn('id="view-fusion"', html)
        self.assertNotIn('id="view-slam"', html)  # no SLAM output, no empty view
        self.assertIn("missing: left camera", html)
        self.assertIn('class="verdict fail"', html)
        self.assertTrue(os.path.exists(os.path.join(d, "three.min.js")))
        self.assertTrue(os.path.exists(os.path.join(d, "viewer3d.js")))
        views = json.loads(html.split("window.SERDP_VIEWS = ", 1)[1].split(";</script>", 1)[0])
        layer = views["fusion"]["layers"][0]
        self.assertEqual(len(R.base64.b64decode(layer["positions"])), 30 * 3 * 4)
        self.assertEqual(R.main([os.path.join(self.dir, "nope")]), 66)


if __name__ == "__main__":
    unittest.main(verbosity=2)
