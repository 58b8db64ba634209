#include "app/viewer/viewer_model.h"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace lidarloc::viewer {

ViewerModel::ViewerModel(std::vector<double> timestamps, std::size_t methods)
    : timestamps_(std::move(timestamps)), method_visible_(methods, true) {
  if (timestamps_.empty()) throw std::invalid_argument("the viewer needs at least one frame");
  play_time_ = timestamps_.front();
}

void ViewerModel::setFrame(std::size_t index) {
  index = std::min(index, frames() - 1);
  if (index != current_) rebuild.scene = true;
  current_ = index;
}

void ViewerModel::jumpTo(std::size_t index) {
  setFrame(index);
  play_time_ = timestamps_[current_];
}

void ViewerModel::seek(std::size_t index) {
  playing_ = false;
  setFrame(index);
}

void ViewerModel::setPlaying(bool playing) {
  playing_ = playing;
  play_time_ = timestamps_[current_];
}

void ViewerModel::setSpeedIndex(int index) { speed_index_ = std::clamp(index, 0, kPlaybackSpeedCount - 1); }

std::optional<std::size_t> ViewerModel::advance(double dt) {
  if (!playing_) return std::nullopt;
  play_time_ += dt * kPlaybackSpeeds[speed_index_];
  std::size_t next = current_;
  while (next + 1 < frames() && timestamps_[next + 1] <= play_time_) ++next;
  setFrame(next);
  if (next + 1 >= frames()) {
    playing_ = false;
    return std::nullopt;
  }
  return next + 1;
}

void ViewerModel::choose(std::size_t method) {
  if (method >= method_visible_.size() || method == chosen_) return;
  chosen_ = method;
  rebuild.scene = true;
}

void ViewerModel::setMethodVisible(std::size_t method, bool visible) {
  method_visible_.at(method) = visible;
  rebuild.scene = true;
}

void ViewerModel::setReferenceVisible(bool visible) {
  reference_visible_ = visible;
  rebuild.scene = true;
}

void ViewerModel::setCameraMode(CameraMode mode) {
  camera_mode_ = mode;
  rebuild.main_camera = true;
}

void ViewerModel::setColoring(PointColoring coloring) {
  display.coloring = coloring;
  rebuild.map_colors = rebuild.scene = true;
}

std::size_t ViewerModel::stepped(std::size_t frames_moved, bool forward) const {
  if (forward) return current_ + frames_moved;
  return current_ >= frames_moved ? current_ - frames_moved : 0;
}

void ViewerModel::apply(ViewerCommand command) {
  switch (command) {
    case ViewerCommand::TogglePlay:
      setPlaying(!playing_);
      break;
    case ViewerCommand::StepForward:
    case ViewerCommand::StepBack:
    case ViewerCommand::LongStepForward:
    case ViewerCommand::LongStepBack: {
      const bool long_step = command == ViewerCommand::LongStepForward || command == ViewerCommand::LongStepBack;
      const bool forward = command == ViewerCommand::StepForward || command == ViewerCommand::LongStepForward;
      seek(stepped(long_step ? kLongStep : 1, forward));
      break;
    }
    case ViewerCommand::FirstFrame:
      jumpTo(0);
      break;
    case ViewerCommand::LastFrame:
      jumpTo(frames() - 1);
      break;
    case ViewerCommand::Faster:
      setSpeedIndex(speed_index_ + 1);
      break;
    case ViewerCommand::Slower:
      setSpeedIndex(speed_index_ - 1);
      break;
    case ViewerCommand::BirdsEyeCamera:
      setCameraMode(CameraMode::BirdsEye);
      break;
    case ViewerCommand::FollowCamera:
      setCameraMode(CameraMode::Follow);
      break;
    case ViewerCommand::FreeCamera:
      setCameraMode(CameraMode::Free);
      break;
    case ViewerCommand::ResetCameras:
      rebuild.main_camera = rebuild.pair_camera = true;
      break;
    case ViewerCommand::ToggleMap:
      display.show_map = !display.show_map;
      break;
    case ViewerCommand::SwapViews:
      display.views_swapped = !display.views_swapped;
      break;
    case ViewerCommand::CycleColoring:
      setColoring(static_cast<PointColoring>((static_cast<int>(display.coloring) + 1) % kColoringCount));
      break;
    case ViewerCommand::SaveView:
      save_requested_ = true;
      break;
    case ViewerCommand::ToggleHelp:
      display.show_help = !display.show_help;
      break;
    case ViewerCommand::Quit:
      quit_ = true;
      break;
  }
}

bool ViewerModel::takeSaveRequest() { return std::exchange(save_requested_, false); }

}  // namespace lidarloc::viewer
