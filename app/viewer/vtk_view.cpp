#include "app/viewer/vtk_view.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkGenericRenderWindowInteractor.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkNew.h>
#include <vtkOpenGLFramebufferObject.h>
#include <vtkCamera.h>
#include <vtkProp.h>
#include <vtkPropCollection.h>
#include <vtkRenderer.h>
#include <vtkRendererCollection.h>
#include <vtkTextureObject.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <cstring>

#include "pipeline/common/error.h"

namespace lidarloc::viewer {

struct VtkView::Impl {
  std::function<void()> make_current;
  std::function<bool()> is_current;
  vtkNew<vtkGenericOpenGLRenderWindow> window;
  vtkNew<vtkGenericRenderWindowInteractor> interactor;
  vtkNew<vtkInteractorStyleTrackballCamera> style;
  vtkNew<vtkCallbackCommand> context_callback;
  bool initialized = false;
  vtkMTimeType rendered_time = 0;  // content time of the last render

  // The latest modification of anything drawn: cameras, renderers, props with their
  // mappers and data. Equal to rendered_time: the last image is still right.
  vtkMTimeType contentTime() {
    vtkMTimeType time = window->GetMTime();
    vtkRendererCollection* renderers = window->GetRenderers();
    renderers->InitTraversal();
    while (vtkRenderer* r = renderers->GetNextItem()) {
      time = std::max({time, r->GetMTime(), r->GetActiveCamera()->GetMTime()});
      vtkPropCollection* props = r->GetViewProps();
      props->InitTraversal();
      while (vtkProp* prop = props->GetNextProp()) time = std::max(time, prop->GetRedrawMTime());
    }
    return time;
  }

  static void onContextEvent(vtkObject*, unsigned long event, void* client, void* call) {
    auto* self = static_cast<Impl*>(client);
    switch (event) {
      case vtkCommand::WindowMakeCurrentEvent:
        self->make_current();
        break;
      case vtkCommand::WindowIsCurrentEvent:
        *static_cast<bool*>(call) = self->is_current();
        break;
      case vtkCommand::WindowSupportsOpenGLEvent:
        *static_cast<int*>(call) = 1;
        break;
      case vtkCommand::WindowIsDirectEvent:
        *static_cast<int*>(call) = 1;
        break;
      default:
        break;
    }
  }
};

VtkView::VtkView(std::function<void()> make_current, std::function<bool()> is_current)
    : impl_(std::make_unique<Impl>()) {
  impl_->make_current = std::move(make_current);
  impl_->is_current = std::move(is_current);
  impl_->context_callback->SetClientData(impl_.get());
  impl_->context_callback->SetCallback(&Impl::onContextEvent);
  for (unsigned long event : {vtkCommand::WindowMakeCurrentEvent, vtkCommand::WindowIsCurrentEvent,
                              vtkCommand::WindowSupportsOpenGLEvent, vtkCommand::WindowIsDirectEvent})
    impl_->window->AddObserver(event, impl_->context_callback);
  // The viewer shows VTK's framebuffer texture itself, so VTK must not blit to screen.
  impl_->window->SetFrameBlitModeToNoBlit();
  impl_->window->SetMultiSamples(0);
  impl_->window->SetReadyForRendering(true);
  impl_->interactor->SetRenderWindow(impl_->window);
  impl_->interactor->SetInteractorStyle(impl_->style);
  // The viewer renders once per UI frame; camera styles must not render on their own.
  impl_->interactor->EnableRenderOff();
}

VtkView::~VtkView() {
  impl_->make_current();
  impl_->window->Finalize();
}

vtkRenderer* VtkView::addRenderer(double xmin, double ymin, double xmax, double ymax) {
  vtkNew<vtkRenderer> renderer;
  renderer->SetViewport(xmin, ymin, xmax, ymax);
  impl_->window->AddRenderer(renderer);
  return renderer;
}

void VtkView::setRenderers(const std::vector<vtkSmartPointer<vtkRenderer>>& renderers) {
  vtkRendererCollection* current = impl_->window->GetRenderers();
  while (current->GetNumberOfItems() > 0) impl_->window->RemoveRenderer(current->GetFirstRenderer());
  for (const auto& r : renderers) impl_->window->AddRenderer(r);
  // The camera style must not keep driving a renderer that is gone.
  impl_->style->SetCurrentRenderer(nullptr);
}

vtkRenderer* VtkView::renderer(int index) const {
  if (index >= impl_->window->GetRenderers()->GetNumberOfItems()) return nullptr;
  return vtkRenderer::SafeDownCast(impl_->window->GetRenderers()->GetItemAsObject(index));
}

void VtkView::render(int width, int height) {
  width = std::max(width, 16);
  height = std::max(height, 16);
  impl_->make_current();
  if (!impl_->initialized) {
    impl_->window->SetSize(width, height);
    impl_->window->InitializeFromCurrentContext();
    impl_->interactor->Initialize();
    impl_->initialized = true;
  }
  const int* size = impl_->window->GetSize();
  if (size[0] != width || size[1] != height) {
    impl_->window->SetSize(width, height);
    impl_->interactor->UpdateSize(width, height);
  }
  const vtkMTimeType content = impl_->contentTime();
  if (content == impl_->rendered_time) return;
  impl_->window->Render();
  impl_->rendered_time = impl_->contentTime();
  if (!impl_->window->GetDisplayFramebuffer() || !impl_->window->GetDisplayFramebuffer()->GetFBOIndex())
    throw Error("VTK did not render: its OpenGL framebuffer could not be created");
}

std::uintptr_t VtkView::texture() const {
  vtkOpenGLFramebufferObject* fbo = impl_->window->GetDisplayFramebuffer();
  if (!fbo || !fbo->GetColorAttachmentAsTextureObject(0)) return 0;
  return fbo->GetColorAttachmentAsTextureObject(0)->GetHandle();
}

int VtkView::width() const { return impl_->window->GetSize()[0]; }
int VtkView::height() const { return impl_->window->GetSize()[1]; }

viz::Image VtkView::readImage() {
  viz::Image image;
  image.width = width();
  image.height = height();
  vtkNew<vtkUnsignedCharArray> pixels;
  impl_->make_current();
  impl_->window->GetPixelData(0, 0, image.width - 1, image.height - 1, /*front=*/1, pixels, /*right=*/0);
  image.rgb.resize(static_cast<std::size_t>(image.width) * image.height * 3);
  const std::size_t row = static_cast<std::size_t>(image.width) * 3;
  // OpenGL rows run bottom to top.
  for (int y = 0; y < image.height; ++y)
    std::memcpy(&image.rgb[y * row], pixels->GetPointer((image.height - 1 - y) * row), row);
  return image;
}

void VtkView::mouseButton(Button button, bool pressed, int x, int y, bool ctrl, bool shift) {
  impl_->interactor->SetEventInformationFlipY(x, y, ctrl, shift);
  unsigned long event = 0;
  switch (button) {
    case Button::Left:
      event = pressed ? vtkCommand::LeftButtonPressEvent : vtkCommand::LeftButtonReleaseEvent;
      break;
    case Button::Middle:
      event = pressed ? vtkCommand::MiddleButtonPressEvent : vtkCommand::MiddleButtonReleaseEvent;
      break;
    case Button::Right:
      event = pressed ? vtkCommand::RightButtonPressEvent : vtkCommand::RightButtonReleaseEvent;
      break;
  }
  impl_->interactor->InvokeEvent(event, nullptr);
}

void VtkView::mouseMove(int x, int y, bool ctrl, bool shift) {
  impl_->interactor->SetEventInformationFlipY(x, y, ctrl, shift);
  impl_->interactor->InvokeEvent(vtkCommand::MouseMoveEvent, nullptr);
}

void VtkView::mouseWheel(double steps, int x, int y) {
  impl_->interactor->SetEventInformationFlipY(x, y, 0, 0);
  impl_->interactor->InvokeEvent(steps > 0 ? vtkCommand::MouseWheelForwardEvent : vtkCommand::MouseWheelBackwardEvent,
                                 nullptr);
}

}  // namespace lidarloc::viewer
