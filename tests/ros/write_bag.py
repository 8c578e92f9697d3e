#!/usr/bin/python3
"""Writes a serdp sim / EuRoC data set as a ROS 1 bag with Debian's python3-rosbag (the
independent writer of the ros/bag test): cam0/cam1 PNGs as sensor_msgs/Image on
/stereo/{left,right}/image_raw, camera_info from calibration.yaml (plumb_bob, the rectifying
R and P of an already parallel pair), stamps = the data set's nanoseconds.

usage: write_bag.py DATASET OUT.bag [--encoding mono8|bgr8|rgb8] [--compression none|bz2|lz4]
                    [--chunk-threshold BYTES]
"""
import argparse
import os
import sys

import rosbag
import rospy
import yaml
from PIL import Image as PilImage
from sensor_msgs.msg import CameraInfo, Image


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
    msgs.sort(key=lambda x: (x[0], x[1]))
    with rosbag.Bag(a.out, "w", compression=a.compression, chunk_threshold=a.chunk_threshold) as bag:
        for ns, _, topic, m in msgs:
            bag.write(topic, m, m.header.stamp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
