# The README's example sweep (docs/sweep.md): two simulated suburb VLP-16 drives and the
# shared MulRan keyframes, lidarloc over a grid of two parameters, PCL GICP at its defaults.
recordings:
  - simulate: {town: suburb, lidar: vlp16, frames: 20, seed: [1, 2]}
  - path: ../../../shared/data/mulran-kaist03
methods:
  lidarloc: {voxel_size: [0.5, 1.0], max_range: [60, 100]}
  pcl-gicp: {}
eval: {align: se3}
