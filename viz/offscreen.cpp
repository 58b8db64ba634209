#include "viz/offscreen.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkImageData.h>
#include <vtkRenderer.h>
#include <vtkRendererCollection.h>
#include <vtkSmartPointer.h>
#include <vtkVersion.h>
#include <vtkWindowToImageFilter.h>
#include <cstring>

#include "pipeline/common/atomic_output.h"
#include "pipeline/common/error.h"
#include "viz/osmesa_context.h"
#include "viz/scenes.h"

namespace lidarloc::viz {

struct OffscreenRenderer::Context {
  OsMesaContext osmesa;
  // One window for every render, so that VTK compiles its shaders once.
  vtkSmartPointer<vtkGenericOpenGLRenderWindow> window;

  ~Context() {
    if (!window) return;
    osmesa.makeCurrent();
    window->Finalize();
  }
};

namespace {

// vtkGenericOpenGLRenderWindow asks its owner about the context through events.
void answerWindowEvent(vtkObject*, unsigned long event, void* client, void* call) {
  auto* context = static_cast<OsMesaContext*>(client);
  switch (event) {
    case vtkCommand::WindowMakeCurrentEvent:
      context->makeCurrent();
      break;
    case vtkCommand::WindowIsCurrentEvent:
      *static_cast<bool*>(call) = context->isCurrent();
      break;
    case vtkCommand::WindowSupportsOpenGLEvent:
    case vtkCommand::WindowIsDirectEvent:
      *static_cast<int*>(call) = 1;
      break;
    default:
      break;
  }
}

}  // namespace

OffscreenRenderer::OffscreenRenderer(int supersampling)
    : context_(std::make_unique<Context>()), supersampling_(std::max(1, supersampling)) {}

OffscreenRenderer::~OffscreenRenderer() = default;

std::string OffscreenRenderer::glInfo() const { return "OSMesa, " + context_->osmesa.describe(); }

std::string OffscreenRenderer::vtkVersion() { return vtkVersion::GetVTKVersion(); }

Image OffscreenRenderer::render(const std::vector<vtkRenderer*>& renderers, ImageSize size) {
  if (size.width < 1 || size.height < 1 || size.width > 16384 || size.height > 16384)
    throw Error("image size " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                " is out of range (1..16384)");
  context_->osmesa.bind(size.width, size.height);
  vtkSmartPointer<vtkGenericOpenGLRenderWindow>& window = context_->window;
  if (!window) {
    window = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
    auto callback = vtkSmartPointer<vtkCallbackCommand>::New();
    callback->SetClientData(&context_->osmesa);
    callback->SetCallback(answerWindowEvent);
    for (unsigned long event : {vtkCommand::WindowMakeCurrentEvent, vtkCommand::WindowIsCurrentEvent,
                                vtkCommand::WindowSupportsOpenGLEvent, vtkCommand::WindowIsDirectEvent})
      window->AddObserver(event, callback);
    window->SetSize(size.width, size.height);
    window->SetMultiSamples(0);
    window->SetReadyForRendering(true);
    if (!window->InitializeFromCurrentContext()) {
      const std::string message = window->GetOpenGLSupportMessage();
      window = nullptr;
      throw Error("VTK could not initialise OpenGL on the OSMesa context: " + message);
    }
  }
  window->SetSize(size.width, size.height);
  for (vtkRenderer* renderer : renderers) window->AddRenderer(renderer);
  window->Render();

  auto grab = vtkSmartPointer<vtkWindowToImageFilter>::New();
  grab->SetInput(window);
  grab->ReadFrontBufferOff();
  grab->ShouldRerenderOff();  // read what Render() drew; do not draw it again
  grab->SetInputBufferTypeToRGB();
  grab->Update();
  Image image = imageFromVtk(grab->GetOutput());

  // Frees the renderers' GL resources now, while the context is current; they can be
  // drawn again later.
  for (vtkRenderer* renderer : renderers) {
    renderer->ReleaseGraphicsResources(window);
    window->RemoveRenderer(renderer);
  }
  return image;
}

Image OffscreenRenderer::render(const Figure& figure, ImageSize size, FigureLayout* layout) {
  const ImageSize large{size.width * supersampling_, size.height * supersampling_};
  const FigureScene scene = buildFigureScene(figure, large, styleScale(size) * supersampling_);
  std::vector<vtkRenderer*> renderers;
  for (const auto& r : scene.renderers) renderers.push_back(r);
  if (layout) *layout = scene.layout.scaled(1.0 / supersampling_);
  return downsample(render(renderers, large), supersampling_);
}

void OffscreenRenderer::writePng(const Figure& figure, const std::filesystem::path& path, ImageSize size,
                                 FigureLayout* layout) {
  writeFileAtomically(path, encodePng(render(figure, size, layout)));
}

}  // namespace lidarloc::viz
