#include "app/viewer/viewer_state.h"

#include <vtkRenderer.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "app/viewer/layout.h"
#include "plots/figures.h"
#include "viz/scenes.h"

namespace lidarloc::viewer {
namespace {

std::vector<Eigen::Vector3f> transformed(const PointCloud& cloud, const Pose& pose) {
  const Eigen::Matrix3f r = pose.rotation().cast<float>();
  const Eigen::Vector3f t = pose.translation().cast<float>();
  std::vector<Eigen::Vector3f> out(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) out[i] = r * cloud.points[i] + t;
  return out;
}

// How often the pair view follows playback [Hz]: each rebuild uploads two scans.
constexpr double kPairRateHz = 4.0;
// While playing, the map is drawn on a grid this many map voxels wide (level of detail).
constexpr double kPlayingMapVoxels = 2.0;

// The pair view shows the scans within this radius of the later one's sensor, as the
// alignment figure of `lidarloc render` does.
constexpr double kPairRadius = 40.0;
// Fonts, lines and points of the viz panels relative to a 1600x1000 figure: readable
// in a side panel of a screen.
constexpr double kPairStyle = 0.6;
// [px] the current pose's marker (the chosen method's larger by kChosenMarkerGrowth), and
// how much larger than the map's points the scan's are drawn.
constexpr float kMarkerSize = 14.f, kChosenMarkerGrowth = 4.f, kScanPointGrowth = 1.f;
// [m] the bird's-eye and free cameras frame the trajectories with this margin around
// them; the bird's-eye one looks down from this far above their extent.
constexpr double kTrajectoryMargin = 20.0, kBirdsEyeClearance = 100.0;
// The follow camera: this far behind the vehicle and above it [m], with this view angle [deg].
constexpr double kFollowDistance = 25.0, kFollowHeight = 12.0, kFollowViewAngle = 50.0;

std::vector<float> heights(const std::vector<Eigen::Vector3f>& points) {
  std::vector<float> z(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) z[i] = points[i].z();
  return z;
}

}  // namespace

void ViewerUi::State::listMapSources() {
  if (!data.prior_map.empty())
    map_sources.push_back({"prior map (" + data.prior_map.filename().string() + ")", true, -1});
  if (!data.hasScans()) return;
  if (data.hasReference()) map_sources.push_back({"reference", false, -1});
  for (std::size_t m = 0; m < data.methods.size(); ++m)
    map_sources.push_back({data.methods[m].name, false, static_cast<int>(m)});
}

void ViewerUi::State::startMap() {
  map.reset();
  map_cloud.reset();
  map_version = ~0ull;
  if (map_source >= map_sources.size()) return;
  const MapSource& source = map_sources[map_source];
  if (source.prior) {
    // Around the path driven: the reference, else the first method's; without either
    // (a recording of scans alone), the whole map.
    const std::vector<Pose> path = data.hasReference() ? data.reference
                                   : hasMethods()      ? data.methods[0].poses
                                                       : std::vector<Pose>{};
    map = std::make_unique<MapBuilder>(data.prior_map, path, options.map);
    return;
  }
  const std::vector<Pose>& poses = source.method < 0 ? data.reference : data.methods[source.method].poses;
  map = std::make_unique<MapBuilder>(*data.recording, poses, options.map);
}

void ViewerUi::State::pollMap() {
  if (!map) return;
  std::uint64_t version = 0;
  auto cloud = map->snapshot(&version);
  if (version == map_version) return;
  map_version = version;
  map_cloud = cloud;
  if (!cloud->points.empty()) {
    height_range = robustRange(heights(cloud->points));
    intensity_range = robustRange(cloud->intensity);
  }
  model.rebuild.map_colors = true;
  model.rebuild.scene = true;  // the scan's colours follow the map's ranges
}

viz::ScenePanel ViewerUi::State::cloudPanel(std::vector<Eigen::Vector3f> points, std::vector<float> intensity,
                                            viz::Color scan_color, float size, PointColoring mode) const {
  viz::ScenePanel panel;
  viz::CloudLayer cloud;
  cloud.points = std::move(points);
  cloud.intensity = std::move(intensity);
  cloud.point_size = size;
  switch (mode) {
    case PointColoring::Height:
      cloud.coloring = viz::CloudColoring::Height;
      panel.color_scale = viz::ColorScale{"height [m]", height_range};
      break;
    case PointColoring::Intensity:
      cloud.coloring = viz::CloudColoring::Intensity;
      panel.color_scale = viz::ColorScale{"intensity", intensity_range};
      break;
    case PointColoring::Scan:
      cloud.coloring = viz::CloudColoring::Fixed;
      cloud.color = scan_color;
      break;
  }
  panel.clouds.push_back(std::move(cloud));
  return panel;
}

void ViewerUi::State::updateMapLayer() {
  if (!model.rebuild.map_colors) return;
  model.rebuild.map_colors = false;
  if (!map_cloud) {
    map_layer->set({});
    playing_map_layer->set({});
    return;
  }
  map_layer->set(cloudPanel(map_cloud->points, map_cloud->intensity, mapColor(), model.display.point_size,
                            model.display.coloring));
  const MapCloud coarse = thinned(*map_cloud, kPlayingMapVoxels * options.map.voxel_size);
  playing_map_layer->set(
      cloudPanel(coarse.points, coarse.intensity, mapColor(), model.display.point_size, model.display.coloring));
}

viz::ScenePanel ViewerUi::State::markerPanel(const Eigen::Vector3d& position, viz::Color color, float size) {
  viz::ScenePanel panel;
  panel.markers.push_back({{position}, color, size});
  return panel;
}

void ViewerUi::State::updateScene() {
  map_layer->setPointSize(model.display.point_size);
  map_layer->setVisible(model.display.show_map && !model.playing());
  playing_map_layer->setPointSize(model.display.point_size);
  playing_map_layer->setVisible(model.display.show_map && model.playing());
  scan_layer->setPointSize(model.display.point_size + kScanPointGrowth);
  scan_layer->setVisible(model.display.show_scan);
  // During playback the scan is drawn at the map's resolution (level of detail: each
  // frame is on screen for a tenth of a second); stopped, in full.
  if (scan_thinned != model.playing()) model.rebuild.scene = true;
  if (!model.rebuild.scene) return;
  model.rebuild.scene = false;

  const viz::Color chosen_color = hasMethods() ? methodColor(model.chosen()) : referenceColor();
  if (data.hasScans()) {
    scan_thinned = model.playing();
    const auto cloud = model.playing()
                           ? std::make_shared<const PointCloud>(thinned(*scans->get(current()), options.map.voxel_size))
                           : scans->get(current());
    const auto world = transformed(*cloud, placingPose());
    // Before the map has points, the ranges come from the scan itself.
    if (!map_cloud || map_cloud->points.empty()) {
      height_range = robustRange(heights(world));
      intensity_range = robustRange(cloud->intensity);
    }
    scan_layer->set(cloudPanel(world, cloud->intensity, chosen_color, model.display.point_size + kScanPointGrowth,
                               model.display.scan_own_color ? PointColoring::Scan : model.display.coloring));
    model.rebuild.pair = true;
  }

  reference_path->setVisible(model.referenceVisible() && data.hasReference());
  reference_marker->setVisible(model.referenceVisible() && data.hasReference());
  if (data.hasReference())
    reference_marker->set(markerPanel(data.reference[current()].translation(), referenceColor(), kMarkerSize));
  for (std::size_t m = 0; m < data.methods.size(); ++m) {
    method_paths[m]->setVisible(model.methodVisible(m));
    method_markers[m]->set(markerPanel(data.methods[m].poses[current()].translation(), methodColor(m),
                                       m == model.chosen() ? kMarkerSize + kChosenMarkerGrowth : kMarkerSize));
    method_markers[m]->setVisible(model.methodVisible(m));
  }
}

void ViewerUi::State::rebuildPair() {
  model.rebuild.pair = false;
  std::vector<vtkSmartPointer<vtkRenderer>> renderers;
  const int half = std::max(1, pair_size.height / 2);
  const bool has_pair = current() > 0 && hasPairPoses() && data.hasScans();
  if (has_pair) {
    // Each panel shows 2 kPairRadius across its width or half height: a point per pixel
    // is all it can show, and software rendering pays for every point drawn.
    const double pixel = 2 * kPairRadius / std::max(1, std::min(pair_size.width, half));
    const PointCloud target = thinned(*scans->get(current()), pixel);
    const PointCloud source = thinned(*scans->get(current() - 1), pixel);
    const std::vector<Pose>& poses = hasMethods() ? data.methods[model.chosen()].poses : data.reference;
    const Pose source_to_target = poses[current()].inverse() * poses[current() - 1];
    const viz::Figure figure = plots::alignmentFigure(target, source, source_to_target, placedBy(), "", kPairRadius);
    for (std::size_t panel = 0; panel < figure.panels.size(); ++panel) {
      auto renderer = viz::buildPanelRenderer(figure.panels[panel], {pair_size.width, half}, kPairStyle);
      renderer->SetViewport(0, panel == 0 ? 0.5 : 0.0, 1, panel == 0 ? 1.0 : 0.5);
      renderers.push_back(renderer);
    }
  } else {
    renderers.push_back(vtkSmartPointer<vtkRenderer>::New());
  }
  if (model.rebuild.pair_camera && has_pair) {
    pair_camera->DeepCopy(renderers.front()->GetActiveCamera());
    model.rebuild.pair_camera = false;
  }
  for (auto& r : renderers) {
    r->SetActiveCamera(pair_camera);
    r->SetBackground(kViewBackground[0], kViewBackground[1], kViewBackground[2]);
    r->SetBackgroundAlpha(1.0);
  }
  pair_view->setRenderers(renderers);
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> ViewerUi::State::trajectoryBounds() const {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  auto grow = [&](const std::vector<Pose>& poses) {
    for (const Pose& p : poses) lo = lo.cwiseMin(p.translation()), hi = hi.cwiseMax(p.translation());
  };
  grow(data.reference);
  for (const MethodResults& m : data.methods) grow(m.poses);
  if (lo.x() > hi.x()) lo = hi = Eigen::Vector3d::Zero();
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(kTrajectoryMargin);
  return {lo - margin, hi + margin};
}

void ViewerUi::State::applyMainCamera(double aspect) {
  vtkCamera* camera = main_view->renderer()->GetActiveCamera();
  const Pose vehicle = placingPose();
  if (model.rebuild.main_camera) {
    model.rebuild.main_camera = false;
    const auto [lo, hi] = trajectoryBounds();
    const Eigen::Vector3d center = (lo + hi) / 2;
    const Eigen::Vector3d extent = hi - lo;
    camera->SetViewUp(0, 1, 0);
    camera->ParallelProjectionOff();
    if (model.cameraMode() == CameraMode::BirdsEye) {
      camera->ParallelProjectionOn();
      camera->SetFocalPoint(center.x(), center.y(), center.z());
      camera->SetPosition(center.x(), center.y(), center.z() + extent.norm() + kBirdsEyeClearance);
      camera->SetParallelScale(0.55 * std::max(extent.y(), extent.x() / std::max(aspect, 0.1)));
    } else if (model.cameraMode() == CameraMode::Follow) {
      const Eigen::Vector3d p = vehicle.translation();
      const double yaw = rpyFromRotation(vehicle.rotation()).yaw;
      const Eigen::Vector3d eye =
          p + Eigen::Vector3d(-kFollowDistance * std::cos(yaw), -kFollowDistance * std::sin(yaw), kFollowHeight);
      camera->SetFocalPoint(p.x(), p.y(), p.z());
      camera->SetPosition(eye.x(), eye.y(), eye.z());
      camera->SetViewUp(0, 0, 1);
      camera->SetViewAngle(kFollowViewAngle);
    } else {
      camera->SetFocalPoint(center.x(), center.y(), center.z());
      camera->SetPosition(center.x(), center.y() - 1, center.z() + 1);
      camera->SetViewUp(0, 0, 1);
      main_view->renderer()->ResetCamera(lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z());
      camera->Azimuth(-30);
      camera->Elevation(-10);
      camera->OrthogonalizeViewUp();
    }
    follow_last = vehicle;
  } else if (model.cameraMode() == CameraMode::Follow) {
    // Keep the viewer's orbit around the vehicle: carry the camera along with the
    // vehicle's motion in the horizontal plane (turning with its heading).
    const double dyaw = rpyFromRotation(vehicle.rotation()).yaw - rpyFromRotation(follow_last.rotation()).yaw;
    const Eigen::AngleAxisd turn(dyaw, Eigen::Vector3d::UnitZ());
    double f[3], e[3];
    camera->GetFocalPoint(f);
    camera->GetPosition(e);
    const Eigen::Vector3d offset = turn * (Eigen::Vector3d(e[0], e[1], e[2]) - Eigen::Vector3d(f[0], f[1], f[2]));
    const Eigen::Vector3d p = vehicle.translation();
    camera->SetFocalPoint(p.x(), p.y(), p.z());
    camera->SetPosition(p.x() + offset.x(), p.y() + offset.y(), p.z() + offset.z());
    double up[3];
    camera->GetViewUp(up);
    const Eigen::Vector3d turned_up = turn * Eigen::Vector3d(up[0], up[1], up[2]);
    camera->SetViewUp(turned_up.x(), turned_up.y(), turned_up.z());
    follow_last = vehicle;
  }
  main_view->renderer()->ResetCameraClippingRange();
}

void ViewerUi::State::applyPairCamera(int width, int height) {
  if (width != pair_size.width || height != pair_size.height) {
    pair_size = {width, height};
    model.rebuild.pair = true;
  }
  if (model.rebuild.pair_camera) model.rebuild.pair = true;
  const auto now = std::chrono::steady_clock::now();
  const bool due = !model.playing() || now - last_pair_rebuild >= std::chrono::duration<double>(1.0 / kPairRateHz);
  if (model.rebuild.pair && due) {
    rebuildPair();
    last_pair_rebuild = now;
    for (int i = 0; vtkRenderer* r = pair_view->renderer(i); ++i) r->ResetCameraClippingRange();
  }
}

fs::path ViewerUi::State::defaultSavePath() const {
  const std::int64_t id = data.recording ? data.recording->info(current()).id : static_cast<std::int64_t>(current());
  char name[64];
  std::snprintf(name, sizeof name, "lidarloc-view-%06lld.png", static_cast<long long>(id));
  return fs::current_path() / name;
}

}  // namespace lidarloc::viewer
