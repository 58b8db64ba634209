// lidarloc-view: the interactive viewer (GLFW window, ImGui panels, VTK 3D views).
// A separate executable from `lidarloc` on purpose: the headless one binds gl* and
// glX* to OSMesa, which would break a real window in the same process.
#define GL_GLEXT_PROTOTYPES
#define GLFW_INCLUDE_GLEXT
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <vector>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "app/viewer/layout.h"
#include "app/viewer/viewer_ui.h"
#include "lidarloc/version.h"
#include "pipeline/common/allocation.h"
#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "viz/image.h"

namespace {

using lidarloc::Error;
namespace fs = std::filesystem;
namespace viewer = lidarloc::viewer;

constexpr const char* kHeadlessHint =
    "to make the figures without a display use `lidarloc render RESULTS --gt RECORDING --out FIGURES`";

std::string g_glfw_error;

void onGlfwError(int code, const char* description) {
  g_glfw_error = description ? description : ("GLFW error " + std::to_string(code));
}

// The window's back buffer as an image (after ImGui drew into it, before the swap).
lidarloc::viz::Image readWindow(int width, int height) {
  lidarloc::viz::Image image;
  image.width = width;
  image.height = height;
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(width) * height * 3);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, pixels.data());
  image.rgb.resize(pixels.size());
  const std::size_t row = static_cast<std::size_t>(width) * 3;
  for (int y = 0; y < height; ++y) std::memcpy(&image.rgb[y * row], &pixels[(height - 1 - y) * row], row);
  return image;
}

// Frame times skip the first frames (fonts, shaders and the first map upload).
void printStats(std::vector<double> frame_ms, const viewer::ViewerUi& ui) {
  constexpr std::size_t kWarmup = 3;
  std::fprintf(stderr, "lidarloc-view: at frame %zu; %s\n", ui.currentFrame(), ui.mapSummary().c_str());
  if (frame_ms.size() <= kWarmup) return;
  frame_ms.erase(frame_ms.begin(), frame_ms.begin() + kWarmup);
  std::sort(frame_ms.begin(), frame_ms.end());
  double sum = 0;
  for (double v : frame_ms) sum += v;
  std::fprintf(stderr, "lidarloc-view: %zu frames drawn: mean %.1f ms, median %.1f ms, p95 %.1f ms, max %.1f ms\n",
               frame_ms.size(), sum / frame_ms.size(), frame_ms[frame_ms.size() / 2],
               frame_ms[frame_ms.size() * 95 / 100], frame_ms.back());
}

void parseSize(const std::string& text, int& width, int& height) {
  int w = 0, h = 0;
  char x = 0;
  if (std::sscanf(text.c_str(), "%d%c%d", &w, &x, &h) != 3 || (x != 'x' && x != 'X') || w < 640 || h < 480 ||
      w > 8192 || h > 8192)
    throw Error("--size must be WIDTHxHEIGHT, at least 640x480, not '" + text + "'");
  width = w;
  height = h;
}

int runViewer(viewer::ViewerOptions options) {
  // The PNGs' names are checked before anything else, and again once the inputs are read.
  const auto checkOutputs = [&] {
    for (const fs::path& png : {options.screenshot, options.view_png, options.pair_png})
      if (!png.empty())
        lidarloc::checkOutputFile(png, viewer::viewerOutputPolicy(options), lidarloc::viz::isLidarlocPng);
  };
  checkOutputs();
  const char* display = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  if ((!display || !*display) && (!wayland || !*wayland))
    throw Error(std::string("no display (DISPLAY is not set): the viewer needs a desktop session; ") + kHeadlessHint);

  // Reading everything before opening the window: bad input fails fast and clearly.
  viewer::ViewerData data =
      viewer::loadViewerData(options.results, options.recording, options.metrics, options.prior_map);
  checkOutputs();

  glfwSetErrorCallback(onGlfwError);
  if (!glfwInit())
    throw Error("cannot open a window on display '" + std::string(display ? display : wayland) + "' (" + g_glfw_error +
                "); " + kHeadlessHint);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 2);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_DEPTH_BITS, 24);
  const bool scripted = !options.screenshot.empty() || !options.view_png.empty() || !options.pair_png.empty();
  // A scripted run must get exactly the requested size (no window manager resizing it).
  if (scripted) glfwWindowHint(GLFW_RESIZABLE, GLFW_FALSE);
  std::string title = "lidarloc view";
  if (!options.results.empty()) title += " - " + options.results.string();
  GLFWwindow* window = glfwCreateWindow(options.width, options.height, title.c_str(), nullptr, nullptr);
  if (!window) {
    glfwTerminate();
    throw Error("cannot create an OpenGL 3.2 core window (" + g_glfw_error + "); " + kHeadlessHint);
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(scripted ? 0 : 1);

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // the layout is fixed: nothing to remember
  ImGui::StyleColorsDark();
  ImGuiStyle& style = ImGui::GetStyle();
  style.WindowRounding = 0;
  style.Colors[ImGuiCol_WindowBg] = ImVec4(viewer::kPanelBackground[0] / 255.f, viewer::kPanelBackground[1] / 255.f,
                                           viewer::kPanelBackground[2] / 255.f, 1.f);
  // Set before ImGui's backend, which then forwards key events here after its own.
  std::vector<viewer::KeyPress> key_presses;
  glfwSetWindowUserPointer(window, &key_presses);
  glfwSetKeyCallback(window, [](GLFWwindow* w, int key, int, int action, int mods) {
    if (action == GLFW_RELEASE) return;
    static_cast<std::vector<viewer::KeyPress>*>(glfwGetWindowUserPointer(w))
        ->push_back({key, (mods & GLFW_MOD_SHIFT) != 0, (mods & GLFW_MOD_CONTROL) != 0});
  });
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 150");

  {
    viewer::ViewerUi ui(
        std::move(data), options, [window] { glfwMakeContextCurrent(window); },
        [window] { return glfwGetCurrentContext() == window; });
    // Scripted runs draw a few frames first: ImGui sizes its windows over the first ones.
    int frames_after_settled = 0;
    constexpr int kFramesBeforeCapture = 3;
    std::vector<double> frame_ms;
    int recent_input = kFramesBeforeCapture;  // frames still to draw without waiting
    while (!glfwWindowShouldClose(window) && !ui.quitRequested()) {
      const auto frame_start = std::chrono::steady_clock::now();
      // Idle, the viewer sleeps until input; ImGui settles in the frames after it.
      if (scripted || ui.animating() || recent_input > 0)
        glfwPollEvents();
      else
        glfwWaitEventsTimeout(0.5);
      int fb_width = 0, fb_height = 0;
      glfwGetFramebufferSize(window, &fb_width, &fb_height);
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      for (const viewer::KeyPress& k : key_presses) ui.keyPressed(k);
      const bool had_keys = !key_presses.empty();
      key_presses.clear();
      ui.frame(fb_width, fb_height);
      ImGui::Render();
      glViewport(0, 0, fb_width, fb_height);
      glClearColor(0, 0, 0, 1);
      glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
      if (scripted && ui.settled() && ++frames_after_settled == kFramesBeforeCapture) {
        if (!options.screenshot.empty()) {
          viewer::writeViewerPng(options.screenshot, lidarloc::viz::encodePng(readWindow(fb_width, fb_height)),
                                 options);
          std::fprintf(stderr, "lidarloc-view: wrote %s (%dx%d)\n", options.screenshot.c_str(), fb_width, fb_height);
        }
        if (!options.view_png.empty()) {
          ui.saveView(options.view_png);
          std::fprintf(stderr, "lidarloc-view: wrote %s\n", options.view_png.c_str());
        }
        if (!options.pair_png.empty()) {
          ui.savePair(options.pair_png);
          std::fprintf(stderr, "lidarloc-view: wrote %s\n", options.pair_png.c_str());
        }
        if (options.exit_after) break;
      }
      glfwSwapBuffers(window);
      const ImGuiIO& io = ImGui::GetIO();
      const bool input = had_keys || ImGui::IsAnyMouseDown() || io.MouseDelta.x != 0 || io.MouseDelta.y != 0 ||
                         io.MouseWheel != 0 || io.InputQueueCharacters.Size > 0 ||
                         std::any_of(std::begin(io.KeysDown), std::end(io.KeysDown), [](bool d) { return d; });
      recent_input = input ? kFramesBeforeCapture : std::max(0, recent_input - 1);
      frame_ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - frame_start).count());
    }
    if (options.stats) printStats(frame_ms, ui);
    glfwMakeContextCurrent(window);
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  lidarloc::keepScanSizedAllocations();
  CLI::App app{"lidarloc-view: explore a `lidarloc run` result and its recording in a window"};
  app.set_version_flag("--version", std::string("lidarloc-view ") + lidarloc::kVersion);
  viewer::ViewerOptions options;
  std::string results, size = "1600x1000";
  std::size_t frame = 0;
  app.add_option("RESULTS", results, "Results folder of `lidarloc run` (or a recording alone)");
  app.add_option("--gt", options.recording, "Recording with the scans and ground truth (default: run.json's)");
  app.add_option("--metrics", options.metrics,
                 "metrics.json of `lidarloc eval` (or its folder); default: RESULTS/metrics.json or RESULTS/eval/, "
                 "else the viewer evaluates against the recording itself");
  app.add_option("--prior-map", options.prior_map,
                 "Show this map folder of `lidarloc map` (default: the one a `lidarloc localize` run names)");
  auto* frame_option = app.add_option("--frame", frame, "Start at this frame index");
  app.add_option("--method", options.method, "Method whose poses place the scan (default: the first)");
  app.add_option("--color", options.coloring, "Point colouring: height, intensity or scan")->capture_default_str();
  app.add_flag("--swap-views", options.swap_views,
               "Start with the pair view in the large place and the 3D view in the small one (key X)");
  app.add_flag("--scan-like-map", options.scan_like_map,
               "Colour the current scan as the map (default: in the colour of the method that places it)");
  app.add_option("--camera", options.camera, "Camera: birdseye, follow or free")->capture_default_str();
  app.add_option("--point-size", options.point_size, "Point size in pixels")->capture_default_str();
  app.add_option("--map-voxel", options.map.voxel_size, "Map voxel size [m]")->capture_default_str();
  app.add_option("--map-frames", options.map.max_frames, "Scans accumulated into the map at most")
      ->capture_default_str();
  app.add_option("--size", size, "Window size WIDTHxHEIGHT")->capture_default_str();
  app.add_option("--screenshot", options.screenshot, "Write the whole window as PNG once the map is complete");
  app.add_option("--save-view", options.view_png, "Write the 3D view alone as PNG once the map is complete");
  app.add_option("--save-pair", options.pair_png,
                 "Write the pair alignment view alone as PNG once the map is complete");
  app.add_flag("--force", options.force,
               "Let --screenshot, --save-view and --save-pair replace files lidarloc did not write (never inputs)");
  app.add_flag("--exit", options.exit_after, "Exit after writing the --screenshot / --save-view / --save-pair files");
  app.add_flag("--play", options.play, "Start playing (with --screenshot: capture at the end of playback)");
  app.add_flag("--stats", options.stats, "Print frame times and the map's build time on exit");
  try {
    app.parse(argc, argv);
    options.results = results;
    if (*frame_option) options.frame = frame;
    parseSize(size, options.width, options.height);
    if (results.empty() && options.recording.empty())
      throw Error("nothing to show: give a results folder of `lidarloc run` and/or --gt RECORDING");
    if (options.exit_after && options.screenshot.empty() && options.view_png.empty() && options.pair_png.empty())
      throw Error("--exit needs --screenshot, --save-view or --save-pair");
    if (options.map.voxel_size <= 0) throw Error("--map-voxel must be positive");
    return runViewer(options);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lidarloc-view: error: %s\n", e.what());
    return 1;
  }
}
