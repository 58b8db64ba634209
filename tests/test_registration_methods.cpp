// Each PCL method recovers a known rigid motion between two scans of a synthetic
// street, and reports non-convergence honestly.
#include <gtest/gtest.h>

#include <algorithm>

#include "pipeline/common/error.h"
#include "pipeline/registration/parameters.h"
#include "pipeline/registration/registry.h"
#include "tests/registration_scene.h"

using namespace lidarloc;
using lidarloc::test::StreetScene;

namespace {

// Registers scan `second` against scan `first` with a fresh method.
FrameRegistration registerPair(const std::string& method, const nlohmann::json& params, const PointCloud& first,
                               const PointCloud& second) {
  const auto registration = createRegistration(method, params);
  const FrameRegistration reference = registration->estimate(first, 0.0);
  EXPECT_TRUE(reference.motion.isApprox(Pose::Identity()));
  registration->commit(Pose::Identity());
  return registration->estimate(second, 0.1);
}

struct Case {
  const char* method;
  double forward;  // m per frame
  double max_error_m;
  double max_error_deg;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.method << " at " << c.forward << " m"; }

class RecoversMotion : public ::testing::TestWithParam<Case> {};

TEST_P(RecoversMotion, BetweenTwoScans) {
  const Case c = GetParam();
  const StreetScene scene;
  // The thesis' ICP pairs points only within 5 cm: its motion has to stay inside that.
  const Pose motion = c.forward < 0.1 ? makePose(Eigen::Vector3d(c.forward, 0.01, 0), RollPitchYaw{0, 0, 0.002})
                                      : test::drivingMotion(c.forward);
  const Pose first_pose = makePose(Eigen::Vector3d(-6, 0, 0), RollPitchYaw{});
  const PointCloud first = scene.scan(first_pose, 1);
  const PointCloud second = scene.scan(first_pose * motion, 2);
  const FrameRegistration r = registerPair(c.method, {}, first, second);
  EXPECT_TRUE(r.converged) << c.method;
  EXPECT_GT(r.iterations, 0);
  EXPECT_LT(test::translationError(r.motion, motion), c.max_error_m) << c.method;
  EXPECT_LT(test::rotationErrorDeg(r.motion, motion), c.max_error_deg) << c.method;
  EXPECT_GT(r.inlier_ratio, 0.5) << c.method;
  EXPECT_EQ(r.points_in, second.size());
  EXPECT_GT(r.points_used, 100u);
  EXPECT_LE(r.points_used, r.points_in);
}

// GICP's result here moves by about a millimetre between compilers (3.03 cm with clang 14).
INSTANTIATE_TEST_SUITE_P(PclMethods, RecoversMotion,
                         ::testing::Values(Case{"thesis-icp", 0.03, 0.01, 0.1}, Case{"pcl-icp", 0.4, 0.03, 0.15},
                                           Case{"pcl-icp-plane", 0.4, 0.03, 0.15}, Case{"pcl-gicp", 0.4, 0.035, 0.15},
                                           Case{"pcl-ndt", 0.4, 0.05, 0.2}),
                         [](const auto& info) {
                           std::string name = info.param.method;
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

TEST(RegistrationMethods, ThesisVoxelIcpRunsTheThesisPipeline) {
  // 1 m voxels and a 5 cm correspondence distance leave few pairs: the thesis'
  // second algorithm barely moves. It must report that, not fake a good fit.
  const StreetScene scene;
  const Pose motion = test::drivingMotion(0.4);
  const PointCloud first = scene.scan(Pose::Identity(), 1);
  const FrameRegistration r = registerPair("thesis-voxel-icp", {}, first, scene.scan(motion, 2));
  EXPECT_LT(r.points_used, first.size() / 5);
  EXPECT_LT(r.inlier_ratio, 0.2);
  EXPECT_GT(test::translationError(r.motion, motion), 0.2);
}

TEST(RegistrationMethods, UsesThePreviousMotionAsGuess) {
  // 1.2 m per frame is beyond pcl-icp's 0.6 m correspondence distance from identity,
  // but within reach from the constant-velocity guess.
  const StreetScene scene;
  const Pose motion = test::drivingMotion(1.2);
  const Pose start = makePose(Eigen::Vector3d(-8, 0, 0), RollPitchYaw{});
  auto third = [&](const std::string& guess) {
    const auto icp = createRegistration("pcl-icp", {{"initial_guess", guess}});
    icp->estimate(scene.scan(start, 1), 0.0);
    icp->commit(Pose::Identity());
    icp->estimate(scene.scan(start * motion, 2), 0.1);
    icp->commit(motion);
    return icp->estimate(scene.scan(start * motion * motion, 3), 0.2);
  };
  const FrameRegistration guided = third("previous-motion");
  EXPECT_TRUE(guided.converged);
  EXPECT_LT(test::translationError(guided.motion, motion), 0.06);
  EXPECT_GT(test::translationError(third("identity").motion, motion), 0.2);
}

TEST(RegistrationMethods, DetectsRunningOutOfIterations) {
  // PCL's hasConverged() is true after the last allowed iteration as well; one
  // iteration cannot settle a 0.4 m motion, and the report must say so.
  const StreetScene scene;
  const Pose motion = test::drivingMotion(0.4);
  const PointCloud first = scene.scan(Pose::Identity(), 1);
  const PointCloud second = scene.scan(motion, 2);
  for (const char* method : {"pcl-icp", "pcl-icp-plane", "pcl-gicp", "pcl-ndt"}) {
    const FrameRegistration r = registerPair(method, {{"max_iterations", 1}}, first, second);
    EXPECT_FALSE(r.converged) << method;
    EXPECT_EQ(r.iterations, 1) << method;
  }
}

TEST(RegistrationMethods, FirstScanIsTheReference) {
  const auto gicp = createRegistration("pcl-gicp");
  const FrameRegistration r = gicp->estimate(StreetScene().scan(Pose::Identity(), 1), 0.0);
  EXPECT_TRUE(r.motion.isApprox(Pose::Identity()));
  EXPECT_EQ(r.iterations, 0);
}

TEST(RegistrationMethods, RejectsUnknownNamesAndParameters) {
  EXPECT_THROW(createRegistration("icp-magic"), Error);
  EXPECT_THROW(createRegistration("pcl-icp", {{"max_iteration", 3}}), Error);
  EXPECT_THROW(createRegistration("pcl-icp", {{"max_iterations", "many"}}), Error);
  EXPECT_THROW(createRegistration("pcl-ndt", {{"outlier_ratio", 1.5}}), Error);
  EXPECT_THROW(createRegistration("pcl-gicp", {{"initial_guess", "oracle"}}), Error);
  try {
    createRegistration("pcl-icp", {{"voxel", 1}});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("source_voxel_size"), std::string::npos) << e.what();
  }
}

// What a method reports it uses (run.json's "parameters") is exactly what
// assets/config/registration.json documents for it: the same keys, each with a doc,
// and the documented default values (a documented 0 that the doc says is derived,
// as lidarloc.voxel_size, is reported as the positive value derived).
TEST(RegistrationMethods, EveryMethodDocumentsItsParameters) {
  const ParameterDefaults& defaults = ParameterDefaults::builtin();
  for (const std::string& method : registrationMethods()) {
    const auto registration = createRegistration(method);
    EXPECT_EQ(registration->name(), method);
    ASSERT_TRUE(defaults.has(method)) << method << " has no section in " << defaults.file();
    EXPECT_GE(defaults.summary(method).size(), 40u) << method;
    const nlohmann::json used = registration->parameters();
    const nlohmann::json& documented = defaults.documented(method);
    ASSERT_FALSE(used.empty()) << method;
    for (const auto& [key, value] : used.items()) {
      ASSERT_TRUE(documented.contains(key)) << method << "." << key << " is used but not documented";
      const std::string doc = documented[key]["doc"].get<std::string>();
      if (documented[key]["value"] == 0 && doc.find("0 derives") != std::string::npos)
        EXPECT_GT(value.get<double>(), 0) << method << "." << key;
      else
        EXPECT_EQ(value, documented[key]["value"])
            << method << "." << key << ": default differs from the documentation";
      EXPECT_GE(doc.size(), 5u) << method << "." << key;
    }
    for (const auto& [key, doc] : documented.items())
      EXPECT_TRUE(used.contains(key)) << method << "." << key << " is documented but the method does not report it";
  }
}

TEST(RegistrationMethods, TooSmallVoxelLeafIsAnError) {
  const auto icp = createRegistration("pcl-icp", {{"source_voxel_size", 0.001}, {"max_range", 0.0}});
  EXPECT_THROW(icp->estimate(StreetScene().scan(Pose::Identity(), 1), 0.0), Error);
}

}  // namespace
