#include "app/viewer/scene_layers.h"

#include <vtkActor.h>
#include <vtkActorCollection.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>

#include "viz/scenes.h"

namespace lidarloc::viewer {

SceneLayer::~SceneLayer() {
  for (const auto& a : actors_) renderer_->RemoveActor(a);
}

void SceneLayer::set(const viz::ScenePanel& panel) {
  // Style 1: point sizes and line widths in the viewer's pixels, as given.
  const auto built = viz::buildPanelRenderer(panel, {1600, 1000}, 1.0);
  for (const auto& a : actors_) renderer_->RemoveActor(a);
  actors_.clear();
  vtkActorCollection* actors = built->GetActors();
  actors->InitTraversal();
  while (vtkActor* a = actors->GetNextActor()) actors_.emplace_back(a);
  for (const auto& a : actors_) {
    built->RemoveActor(a);
    a->SetVisibility(visible_);
    renderer_->AddActor(a);
  }
}

void SceneLayer::setVisible(bool visible) {
  visible_ = visible;
  for (const auto& a : actors_) a->SetVisibility(visible);
}

void SceneLayer::setPointSize(float pixels) {
  for (const auto& a : actors_)
    if (!a->GetProperty()->GetRenderPointsAsSpheres())  // markers keep their size
      a->GetProperty()->SetPointSize(pixels);
}

}  // namespace lidarloc::viewer
