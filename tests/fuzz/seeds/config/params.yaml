pcl-icp:
  max_iterations: 30
plausibility:
  min_inlier_ratio: 0.2
  reject_unconverged: true
base: &b {max_iterations: 5}
pcl-ndt: *b
