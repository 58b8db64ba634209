// The headless backend: VTK through OSMesa with no display.
#include <vtkActor.h>
#include <vtkLight.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>
#include <vtkSphereSource.h>

#include <cstdlib>

#include "pipeline/common/atomic_output.h"
#include "tests/test_support.h"
#include "viz/offscreen.h"

namespace lidarloc::viz {
namespace {

float brightness(const Color& c) { return (c.r + c.g + c.b) / 3; }

TEST(Offscreen, LitSphereWithoutDisplay) {
  ::unsetenv("DISPLAY");
  OffscreenRenderer renderer;
  EXPECT_NE(renderer.glInfo().find("OpenGL"), std::string::npos) << renderer.glInfo();

  auto sphere = vtkSmartPointer<vtkSphereSource>::New();
  sphere->SetThetaResolution(64);
  sphere->SetPhiResolution(64);
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputConnection(sphere->GetOutputPort());
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(1.0, 0.3, 0.1);
  actor->GetProperty()->SetSpecular(0);
  auto scene = vtkSmartPointer<vtkRenderer>::New();
  scene->AddActor(actor);
  scene->SetBackground(0.1, 0.2, 0.4);
  // A light from the upper left, so that brightness falls off towards the lower right.
  scene->AutomaticLightCreationOff();
  auto light = vtkSmartPointer<vtkLight>::New();
  light->SetLightTypeToSceneLight();
  light->SetPosition(-5, 5, 5);
  light->SetFocalPoint(0, 0, 0);
  scene->AddLight(light);
  scene->ResetCamera();

  const Image image = renderer.render({scene.GetPointer()}, {320, 240});
  ASSERT_EQ(image.width, 320);
  ASSERT_EQ(image.height, 240);
  // Background in the corners, the sphere's colour in the middle.
  const Color corner = image.at(2, 2);
  EXPECT_NEAR(corner.r, 0.1, 0.02);
  EXPECT_NEAR(corner.g, 0.2, 0.02);
  EXPECT_NEAR(corner.b, 0.4, 0.02);
  const Color centre = image.at(160, 120);
  EXPECT_GT(centre.r, centre.g + 0.2f);
  EXPECT_GT(centre.r, centre.b + 0.2f);
  // Lit from the upper left: that side is brighter than the lower right.
  EXPECT_GT(brightness(image.at(130, 95)), brightness(image.at(195, 150)) + 0.1f);

  // A second render on the same context works too (reports render many figures).
  const Image again = renderer.render({scene.GetPointer()}, {200, 100});
  EXPECT_EQ(again.width, 200);
  EXPECT_GT(again.at(100, 50).r, again.at(100, 50).b + 0.2f);
  writeFileAtomically(test::scratchDir() / "sphere.png", encodePng(image));
}

}  // namespace
}  // namespace lidarloc::viz
