#pragma once
// The viewer's state between frames, and what keeps its views up to date: the map
// being built, the scene layers, the pair view and the cameras (viewer_state.cpp).
// viewer_ui.cpp draws the panels and handles input with it. Internal to the viewer.
#include <vtkCamera.h>
#include <vtkNew.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "app/viewer/metrics_table.h"
#include "app/viewer/palette.h"
#include "app/viewer/run_data.h"
#include "app/viewer/scan_store.h"
#include "app/viewer/scene_layers.h"
#include "app/viewer/viewer_model.h"
#include "app/viewer/viewer_ui.h"
#include "app/viewer/vtk_view.h"
#include "viz/figure.h"

namespace lidarloc::viewer {
namespace fs = std::filesystem;

// Per-frame quantities of one trajectory, for the time plots.
struct TrajectorySeries {
  std::vector<double> x, y, z, roll, pitch, yaw;  // metres, degrees (angles unwrapped)
  std::vector<double> error;                      // position error to the reference [m], NaN without one
};

struct ViewerUi::State {
  ViewerData data;
  ViewerOptions options;
  std::function<void()> make_current;
  std::unique_ptr<ScanCache> scans;
  std::unique_ptr<MapBuilder> map;
  // What the map can be made of: the prior map, or the scans placed by the reference
  // or by a method. map_source indexes map_sources.
  struct MapSource {
    std::string label;
    bool prior = false;
    int method = -1;  // scans placed by this method's poses; -1: by the reference
  };
  std::vector<MapSource> map_sources;
  std::size_t map_source = 0;
  std::uint64_t map_version = ~0ull;
  std::shared_ptr<const MapCloud> map_cloud;
  std::pair<float, float> height_range{0.f, 1.f}, intensity_range{0.f, 1.f};

  // The frame, playback, selection, display settings and what to rebuild.
  ViewerModel model;
  bool scan_thinned = false;  // the scan on screen is the thinned one of playback
  std::chrono::steady_clock::time_point last_tick = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_pair_rebuild;
  Pose follow_last = Pose::Identity();

  std::unique_ptr<VtkView> main_view, pair_view;
  // Layers of the main view (each rebuilt by viz when its data changes).
  std::unique_ptr<SceneLayer> map_layer, scan_layer, reference_path, reference_marker;
  std::unique_ptr<SceneLayer> playing_map_layer;  // the map, coarser, shown while playing
  std::vector<std::unique_ptr<SceneLayer>> method_paths, method_markers;
  vtkNew<vtkCamera> pair_camera;
  viz::ImageSize pair_size{0, 0};

  MetricsTable metrics;
  std::string error_title = "position error [m]";
  TrajectorySeries reference_series;
  std::vector<TrajectorySeries> method_series;
  std::vector<double> plot_times;

  std::vector<KeyPress> key_presses;  // since the last frame
  std::string status;                 // what the last save did

  State(ViewerData d, const ViewerOptions& o)
      : data(std::move(d)), options(o), model(data.timestamps, data.methods.size()) {}

  std::size_t frames() const { return data.frameCount(); }
  std::size_t current() const { return model.current(); }
  bool hasMethods() const { return !data.methods.empty(); }

  // The pose that places the current scan: the chosen method's, else the reference,
  // else (a recording without poses) the sensor frame itself.
  Pose placingPose() const {
    if (hasMethods()) return data.methods[model.chosen()].poses[current()];
    if (data.hasReference()) return data.reference[current()];
    return Pose::Identity();
  }

  bool hasPairPoses() const { return hasMethods() || data.hasReference(); }
  // Who placed the scan (and moved the pair), for the views' captions.
  const char* placedBy() const {
    if (hasMethods()) return data.methods[model.chosen()].name.c_str();
    return data.hasReference() ? "reference" : "none (no poses: sensor frame)";
  }

  // The prior map first (what a localization ran in), then the reference's scans.
  void listMapSources();
  bool showsPriorMap() const { return map_source < map_sources.size() && map_sources[map_source].prior; }
  // (Re)starts building the map of map_source in the background; pollMap takes what
  // it has built so far.
  void startMap();
  void pollMap();

  // A cloud coloured by height or intensity on the map's ranges (so that scan and map
  // agree), or in one colour per scan.
  viz::ScenePanel cloudPanel(std::vector<Eigen::Vector3f> points, std::vector<float> intensity, viz::Color scan_color,
                             float size, PointColoring mode) const;

  void updateMapLayer();
  static viz::ScenePanel markerPanel(const Eigen::Vector3d& position, viz::Color color, float size);
  // The scan, paths and markers of the current frame, when something changed.
  void updateScene();

  // The pair as `lidarloc render` draws it (plots::alignmentFigure): before, both
  // scans in their own frames; after, the earlier scan (source) moved into the later
  // one's frame (target) by T = inv(P_k) * P_{k-1}, as in the thesis' pair files.
  // One camera for both panels, kept across frames until reset. It is taken from the
  // first renderer that shows a pair: the empty one at the first frame (where playback
  // starts) has a default camera that sees nothing of the later pairs.
  void rebuildPair();

  // Bounds of everything drawn of the trajectories: min and max corners.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> trajectoryBounds() const;

  // The main view's camera: placed for the mode on a reset (bird's-eye over the paths,
  // behind the vehicle when following), then kept by the user's mouse.
  void applyMainCamera(double aspect);

  // During playback the pair is rebuilt (scans re-uploaded) at kPairRateHz at most; it
  // always shows the current pair once playback stops.
  void applyPairCamera(int width, int height);

  // Where P saves the 3D view: the working folder, named by the frame's id.
  fs::path defaultSavePath() const;
};

}  // namespace lidarloc::viewer
