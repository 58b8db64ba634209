#!/usr/bin/python3
"""Writes a ROS1 bag with Debian's python3-rosbag from a JSON description, so that the
tests read bags written by ROS's own writer, not by lidarloc.

Usage: ros1_bag_from_json.py SPEC.json OUT.bag

SPEC: {"compression": "none" | "bz2" | "lz4", "messages": [MESSAGE, ...]} where MESSAGE is
  {"type": "cloud", "topic", "stamp", "frame_id", "fields": [[name, offset, datatype, count], ...],
   "point_step", "is_bigendian", "points": [[value per field, null for NaN], ...]}
     or instead of "points" a binary PCD file ("pcd": path) whose body is copied as the data;
     optional "height", "width", "row_step" (rows laid out with it) and "data_length" (the
     data cut to it, to write malformed clouds)
  {"type": "odometry", "topic", "stamp", "frame_id", "child_frame_id", "position": [x, y, z],
   "orientation": [x, y, z, w]}
  {"type": "pose", "topic", "stamp", "frame_id", "position", "orientation"}
  {"type": "tf", "topic", "stamp", "transforms": [[parent, child, [x, y, z], [qx, qy, qz, qw]], ...]}
Each message is recorded at its stamp ("record_time" overrides).
"""
import json
import struct
import sys

import rosbag
import genpy
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import PointCloud2, PointField
from tf2_msgs.msg import TFMessage

FORMATS = {1: "b", 2: "B", 3: "h", 4: "H", 5: "i", 6: "I", 7: "f", 8: "d"}


def pcd_body(path):
    """The binary body and point count of a PCD file written with DATA binary."""
    with open(path, "rb") as f:
        data = f.read()
    points = 0
    offset = 0
    while True:
        end = data.index(b"\n", offset)
        line = data[offset:end].decode("ascii").split()
        offset = end + 1
        if line and line[0] == "POINTS":
            points = int(line[1])
        if line and line[0] == "DATA":
            if line[1] != "binary":
                raise SystemExit(path + ": only DATA binary PCD files are copied")
            return data[offset:], points


def cloud_message(m):
    msg = PointCloud2()
    msg.header.stamp = genpy.Time.from_sec(m["stamp"])
    msg.header.frame_id = m["frame_id"]
    msg.fields = [PointField(name=n, offset=o, datatype=d, count=c) for n, o, d, c in m["fields"]]
    msg.is_bigendian = bool(m.get("is_bigendian", False))
    msg.point_step = m["point_step"]
    if "pcd" in m:
        body, count = pcd_body(m["pcd"])
        msg.height, msg.width = 1, count
        msg.row_step = msg.point_step * count
        data = body[: msg.row_step]  # without any bytes after the last point
    else:
        points = m["points"]
        msg.height = m.get("height", 1)
        msg.width = m.get("width", len(points) // msg.height)
        msg.row_step = m.get("row_step", msg.point_step * msg.width)
        endian = ">" if msg.is_bigendian else "<"
        # Room for fields that stick out of point_step or row_step (malformed clouds);
        # the data is then cut to row_step x height.
        buffer = bytearray(msg.row_step * msg.height + 64 * len(points) + 64)
        for i, values in enumerate(points):
            start = (i // msg.width) * msg.row_step + (i % msg.width) * msg.point_step
            for (name, offset, datatype, _), value in zip(m["fields"], values):
                value = float("nan") if value is None else value
                struct.pack_into(endian + FORMATS[datatype], buffer, start + offset, value)
        data = bytes(buffer[: msg.row_step * msg.height])
    msg.data = data[: m.get("data_length", len(data))]
    msg.is_dense = False
    return msg


def pose_into(pose, m):
    pose.position.x, pose.position.y, pose.position.z = m["position"]
    o = pose.orientation
    o.x, o.y, o.z, o.w = m["orientation"]


def message(m):
    if m["type"] == "cloud":
        return cloud_message(m)
    if m["type"] == "odometry":
        msg = Odometry()
        msg.child_frame_id = m["child_frame_id"]
        pose_into(msg.pose.pose, m)
    elif m["type"] == "pose":
        msg = PoseStamped()
        pose_into(msg.pose, m)
    elif m["type"] == "tf":
        msg = TFMessage()
        for parent, child, t, q in m["transforms"]:
            ts = TransformStamped()
            ts.header.stamp = genpy.Time.from_sec(m["stamp"])
            ts.header.frame_id = parent
            ts.child_frame_id = child
            ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z = t
            r = ts.transform.rotation
            r.x, r.y, r.z, r.w = q
            msg.transforms.append(ts)
        return msg
    else:
        raise SystemExit("unknown message type " + m["type"])
    msg.header.stamp = genpy.Time.from_sec(m["stamp"])
    msg.header.frame_id = m["frame_id"]
    return msg


def main():
    spec_path, out_path = sys.argv[1:3]
    with open(spec_path) as f:
        spec = json.load(f)
    with rosbag.Bag(out_path, "w", compression=spec.get("compression", "none")) as bag:
        for m in spec["messages"]:
            bag.write(m["topic"], message(m), genpy.Time.from_sec(m.get("record_time", m["stamp"])))


if __name__ == "__main__":
    main()
