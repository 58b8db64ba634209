#pragma once
// Car models shared by the parked cars of a town and the moving traffic, and the pose
// of a vehicle whose wheels stand on the ground.
#include <Eigen/Geometry>
#include <vector>

#include "pipeline/simulation/mesh.h"
#include "pipeline/simulation/random.h"

namespace lidarloc::sim {

class Town;

struct CarShape {
  const char* name;
  double length, width, height;  // metres
  double wheelbase() const { return 0.6 * length; }
  double track() const { return width - 0.2; }
};
const std::vector<CarShape>& carShapes();
const CarShape& randomCarShape(Rng& rng);

// A common car paint (white, silver, black, red, ...) with its reflectivity.
Material randomCarPaint(Rng& rng, Surface surface);

// A car in its own frame (x forward, y left, z up; origin on the ground under its
// centre): body on four wheels, a glass cabin.
// licence_plates: a retroreflective plate at the front and the back.
TriangleMesh carModel(const CarShape& shape, const Material& paint, Surface surface, bool licence_plates = false);

void appendTransformed(TriangleMesh& target, const TriangleMesh& model, const Eigen::Isometry3d& pose);

// The pose of a vehicle at xy with the given heading (radians, counter-clockwise from
// +x) whose four wheels touch the town's ground: origin on the ground, pitch and roll
// from the ground under the wheels.
Eigen::Isometry3d groundedPose(const Town& town, const Eigen::Vector2d& xy, double heading, double wheelbase,
                               double track);

}  // namespace lidarloc::sim
