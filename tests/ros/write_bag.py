#!/usr/bin/python3
"""Writes a serdp sim / EuRoC data set as a ROS 1 bag with Debian's python3-rosbag (the
independent writer of the ros/bag test): cam0/cam1 PNGs as sensor_msgs/Image on
/stereo/{left,right}/image_raw, camera_info from calibration.yaml (plumb_bob, the rectifying
R and P of an already parallel pair), stamps = the data set's nanoseconds. With --sonar also
the pings (sonar/pings.raw) as serdp_msgs/OculusPing on /sonar/raw and the sonar extrinsic
as /tf_static (tf2_msgs/TFMessage: left_camera -> sonar, ROS sonar axes), types Debian ships
no Python class for, written through rosbag's duck-typed message interface.

usage: write_bag.py DATASET OUT.bag [--encoding mono8|bgr8|rgb8] [--compression none|bz2|lz4]
                    [--chunk-threshold BYTES] [--sonar]
"""
import argparse
import hashlib
import io
import math
import os
import struct
import sys

import rosbag
import rospy
import yaml
from PIL import Image as PilImage
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import CameraInfo, Image

HEADER_DEF = "=" * 80 + "\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n"


class OculusPing:
    """serdp_msgs/OculusPing: the Oculus message bytes as received (docs/ros.md)."""
    _type = "serdp_msgs/OculusPing"
    _full_text = "Header header\nuint8[] data\n\n" + HEADER_DEF
    _md5sum = hashlib.md5(_full_text.encode()).hexdigest()  # any 32 hex digits: serdp does not check it

    def __init__(self, stamp, frame_id, data):
        self.stamp, self.frame_id, self.data = stamp, frame_id, data

    def serialize(self, buff):
        f = self.frame_id.encode()
        buff.write(struct.pack("<III", 0, self.stamp.secs, self.stamp.nsecs) + struct.pack("<I", len(f)) + f)
        buff.write(struct.pack("<I", len(self.data)) + self.data)


class TFMessage:
    """tf2_msgs/TFMessage: geometry_msgs/TransformStamped[] transforms."""
    _type = "tf2_msgs/TFMessage"
    _md5sum = "94810edda583a504dfda3829e70d7eec"
    _full_text = "geometry_msgs/TransformStamped[] transforms\n\n" + "=" * 80 + "\nMSG: geometry_msgs/TransformStamped\n" + \
        TransformStamped._full_text

    def __init__(self, transforms):
        self.transforms = transforms

    def serialize(self, buff):
        buff.write(struct.pack("<I", len(self.transforms)))
        for t in self.transforms:
            t.serialize(buff)


def quaternion(m):
    """Unit quaternion (x, y, z, w) of a 3x3 rotation given row-major as a list of rows."""
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return ((m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s)
    i = max(range(3), key=lambda k: m[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + m[i][i] - m[j][j] - m[k][k]) * 2
    q = [0.0, 0.0, 0.0, (m[k][j] - m[j][k]) / s]
    q[i] = 0.25 * s
    q[j] = (m[j][i] + m[i][j]) / s
    q[k] = (m[k][i] + m[i][k]) / s
    return tuple(q)


def sonar_messages(dataset, first_stamp):
    """/tf_static at the first stamp and /sonar/raw per ping of the data set."""
    e = opencv_matrices(os.path.join(dataset, "sonar_extrinsic.yaml"))
    R = [e["R"][0:3], e["R"][3:6], e["R"][6:9]]  # X_sonar = R X_left + t (serdp sonar axes)
    t = e["t"]
    M = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]  # ROS sonar axes from serdp's: x_ros = M x_serdp
    # The sonar frame in the left camera: p_left = R^T M^T p_ros - R^T t.
    Rt = [[R[c][r] for c in range(3)] for r in range(3)]
    L = [[sum(Rt[r][k] * M[c][k] for k in range(3)) for c in range(3)] for r in range(3)]
    tf = TransformStamped()
    tf.header.stamp = first_stamp
    tf.header.frame_id = "left_camera"
    tf.child_frame_id = "sonar"
    tr = [-sum(Rt[r][k] * t[k] for k in range(3)) for r in range(3)]
    tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z = tr
    q = quaternion(L)
    r = tf.transform.rotation
    r.x, r.y, r.z, r.w = q
    out = [(first_stamp.to_nsec(), -1, "/tf_static", TFMessage([tf]), first_stamp)]
    raw = open(os.path.join(dataset, "sonar", "pings.raw"), "rb").read()
    for line in open(os.path.join(dataset, "sonar", "pings.csv")):
        if line.startswith("#") or not line.strip():
            continue
        _, ns, off, size = (int(x) for x in line.strip().split(",")[:4])
        stamp = rospy.Time(ns // 1000000000, ns % 1000000000)
        out.append((ns, 4, "/sonar/raw", OculusPing(stamp, "sonar", raw[off:off + size]), stamp))
    return out


def opencv_matrices(path):
    # OpenCV's YAML: drop the %YAML line and the !!opencv-matrix tags.
    text = open(path).read().replace("%YAML:1.0", "").replace("!!opencv-matrix", "")
    doc = yaml.safe_load(text)
    return {k: (v["data"] if isinstance(v, dict) else v) for k, v in doc.items()}


def read_csv(path):
    rows = []
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        stamp, name = line.strip().split(",")[:2]
        rows.append((int(stamp), name))
    return rows


def main():
    p = argparse.ArgumentParser()
    p.add_argument("dataset")
    p.add_argument("out")
    p.add_argument("--encoding", default="mono8")
    p.add_argument("--compression", default="none")
    p.add_argument("--chunk-threshold", type=int, default=768 * 1024)
    p.add_argument("--sonar", action="store_true")
    a = p.parse_args()
    mav0 = os.path.join(a.dataset, "mav0") if os.path.isdir(os.path.join(a.dataset, "mav0")) else a.dataset
    cal = opencv_matrices(os.path.join(a.dataset, "calibration.yaml"))
    w, h = int(cal["image_width"]), int(cal["image_height"])
    # camera_info's R / P below describe a rectified parallel pair: the sim's head is one.
    if [round(x, 12) for x in cal["R"]] != [1, 0, 0, 0, 1, 0, 0, 0, 1] or any(abs(x) > 1e-12 for x in cal["T"][1:]):
        sys.exit("write_bag.py: only a parallel stereo pair (R = I, T = (-B, 0, 0)) as camera_info")

    def info(side, stamp):
        k = cal["K1" if side == 0 else "K2"]
        m = CameraInfo()
        m.header.stamp = stamp
        m.header.frame_id = "left_camera" if side == 0 else "right_camera"
        m.width, m.height = w, h
        m.distortion_model = "plumb_bob"
        m.D = list(cal["D1" if side == 0 else "D2"])
        m.K = list(k)
        m.R = [1, 0, 0, 0, 1, 0, 0, 0, 1]
        tx = -k[0] * abs(cal["T"][0]) if side == 1 else 0.0  # Tx = -f B
        m.P = [k[0], 0, k[2], tx, 0, k[4], k[5], 0, 0, 0, 1, 0]
        return m

    cams = [read_csv(os.path.join(mav0, "cam%d" % i, "data.csv")) for i in (0, 1)]
    msgs = []
    for side, rows in enumerate(cams):
        topic = "/stereo/%s/" % ("left" if side == 0 else "right")
        for ns, name in rows:
            stamp = rospy.Time(ns // 1000000000, ns % 1000000000)
            img = PilImage.open(os.path.join(mav0, "cam%d" % side, "data", name))
            img = img.convert("L" if a.encoding == "mono8" else "RGB")
            m = Image()
            m.header.stamp = stamp
            m.header.frame_id = "left_camera" if side == 0 else "right_camera"
            m.width, m.height = img.size
            m.encoding = a.encoding
            m.step = m.width * (1 if a.encoding == "mono8" else 3)
            data = img.tobytes()
            if a.encoding == "bgr8":
                b = bytearray(data)
                b[0::3], b[2::3] = data[2::3], data[0::3]
                data = bytes(b)
            m.data = data
            msgs.append((ns, side, topic + "image_raw", m))
            msgs.append((ns, side + 2, topic + "camera_info", info(side, stamp)))
    msgs = [(ns, order, topic, m, m.header.stamp) for ns, order, topic, m in msgs]
    if a.sonar:
        msgs += sonar_messages(a.dataset, min(msgs, key=lambda x: x[0])[4])
    msgs.sort(key=lambda x: (x[0], x[1]))
    with rosbag.Bag(a.out, "w", compression=a.compression, chunk_threshold=a.chunk_threshold) as bag:
        for ns, _, topic, m, stamp in msgs:
            bag.write(topic, m, stamp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
