#!/usr/bin/python3
"""The KITTI odometry devkit's drift (evaluate_odometry.cpp), written from its definition
in numpy, as an oracle for lidarloc's: it shares no code, loader or correction with it.

Usage: kitti_devkit_oracle.py GROUND_TRUTH ESTIMATE [LENGTH...]
Prints 'segment FIRST LAST LENGTH T_ERR R_ERR' per segment, then
'total SEGMENTS T_ERR_PERCENT R_ERR_DEG_PER_100M'.

As the devkit: the files' 3x4 values as they are (loadPoses), general inverses
(Matrix::inv), and single precision for the path distances, the per-segment errors and
their sums (trajectoryDistances, rotationError, translationError, saveStats).
"""
import math
import sys

import numpy as np

f32 = np.float32


def load_poses(path):
    poses = []
    with open(path) as text:
        for line in text:
            values = [float(v) for v in line.split()]
            if not values:
                continue
            if len(values) != 12:
                sys.exit(f"{path}: a line of {len(values)} numbers, expected 12")
            pose = np.eye(4)
            pose[:3, :] = np.array(values).reshape(3, 4)
            poses.append(pose)
    return poses


def trajectory_distances(poses):
    dist = [f32(0)]
    for previous, current in zip(poses, poses[1:]):
        dx, dy, dz = (f32(previous[k, 3] - current[k, 3]) for k in range(3))
        dist.append(f32(dist[-1] + np.sqrt(dx * dx + dy * dy + dz * dz)))
    return dist


def last_frame_from_segment_length(dist, first, length):
    for i in range(first, len(dist)):
        if dist[i] > f32(dist[first] + length):
            return i
    return -1


def rotation_error(e):
    a, b, c = f32(e[0, 0]), f32(e[1, 1]), f32(e[2, 2])
    d = f32(0.5 * (float(f32(f32(a + b) + c)) - 1.0))
    return np.arccos(max(min(d, f32(1)), f32(-1)))


def translation_error(e):
    dx, dy, dz = f32(e[0, 3]), f32(e[1, 3]), f32(e[2, 3])
    return np.sqrt(dx * dx + dy * dy + dz * dz)


def main():
    gt, est = load_poses(sys.argv[1]), load_poses(sys.argv[2])
    if len(gt) != len(est):
        sys.exit(f"{len(gt)} ground-truth poses but {len(est)} estimated poses")
    lengths = [f32(v) for v in sys.argv[3:]] or [f32(100 * k) for k in range(1, 9)]
    dist = trajectory_distances(gt)
    t_sum, r_sum, count = f32(0), f32(0), 0
    for first in range(0, len(gt), 10):
        for length in lengths:
            last = last_frame_from_segment_length(dist, first, length)
            if last == -1:
                continue
            delta_gt = np.linalg.inv(gt[first]) @ gt[last]
            delta_est = np.linalg.inv(est[first]) @ est[last]
            error = np.linalg.inv(delta_est) @ delta_gt
            r_err, t_err = f32(rotation_error(error) / length), f32(translation_error(error) / length)
            print(f"segment {first} {last} {float(length):g} {float(t_err):.9e} {float(r_err):.9e}")
            t_sum, r_sum, count = f32(t_sum + t_err), f32(r_sum + r_err), count + 1
    if count == 0:
        sys.exit("no segment")
    t_mean, r_mean = f32(t_sum / f32(count)), f32(r_sum / f32(count))
    print(f"total {count} {100.0 * float(t_mean):.9e} {100.0 * float(r_mean) * 180.0 / math.pi:.9e}")


if __name__ == "__main__":
    main()
