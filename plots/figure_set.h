#pragma once
// The figures of a recording or of an evaluation, as a list of jobs that build each
// figure when asked: `lidarloc render` and `lidarloc report` render them one at a
// time, so that only one figure's data (a map of many scans) is in memory at once.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/evaluation/evaluation.h"
#include "pipeline/recording/recording.h"
#include "plots/figures.h"
#include "viz/figure.h"

namespace lidarloc {
struct MapAccuracy;
}

namespace lidarloc::plots {

struct FigureJob {
  std::string file;     // e.g. "01_path.png"
  std::string caption;  // one sentence for the report
  std::function<viz::Figure()> build;
};

struct FigureSetOptions {
  std::size_t map_scans = 60;  // scans accumulated in each map, evenly spaced over the frames
  double map_voxel = 0.2;      // [m]
  double map_range = 50;       // points farther from their sensor are left out [m]
  double alignment_crop = 35;  // scan alignment figure: radius shown around the sensor [m]
  // The source frame (index in the recording) of the scan alignment figure; unset:
  // the associated frame in the middle of the run.
  std::optional<std::size_t> pair_frame;
};

// Figures 1-4 of the ground truth alone: the path, x/y/z, roll/pitch/yaw and the
// quaternion over time (the thesis' Figures 4.2-4.5); and 11, the town from above,
// when the recording was simulated (both functions).
std::vector<FigureJob> referenceFigureJobs(const evaluation::GroundTruth& ground_truth);

// Figures 1-8 of an evaluation, and when recording (the ground truth's, with scans) is
// given, per method 9 (a scan pair before and after alignment), 10 (maps) and, for a
// recording simulated in a town that is still there, 14 (the map's distances to the
// town's true surfaces). The evaluation and recording must outlive the jobs.
std::vector<FigureJob> evaluationFigureJobs(const evaluation::Evaluation& evaluation, const Recording* recording,
                                            const FigureSetOptions& options);

// What a map-accuracy figure shows of a map (`map-eval`, figure 14): its points, moved
// by the accuracy's alignment when it has one, their distances and moving flags, the
// worst areas, and a colour scale that holds most static points.
MapErrors mapErrorsOf(const MapAccuracy& accuracy, std::vector<Eigen::Vector3f> points);

// Segment lengths for the KITTI drift that fit a ground-truth path: the devkit's
// 100..800 m when it is long enough, else eight round lengths up to about its length.
std::vector<double> driftLengthsFor(double path_length);

}  // namespace lidarloc::plots
