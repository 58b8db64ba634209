// Fuzzes the pose-file readers: the first byte picks KITTI, TUM, CARLA actor
// transform, CARLA relative transform, times or KITTI calib.
#include "pipeline/common/error.h"
#include "pipeline/recording/poses_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const auto path = lidarloc::fuzz::inputFile(data + 1, size - 1, "poses.txt");
  try {
    switch (data[0] % 6) {
      case 0:
        lidarloc::readKittiPoses(path);
        break;
      case 1:
        lidarloc::readTumPoses(path);
        break;
      case 2:
        lidarloc::readCarlaActorTransform(path);
        break;
      case 3:
        lidarloc::readCarlaRelativeTransform(path);
        break;
      case 4:
        lidarloc::readTimes(path);
        break;
      default:
        lidarloc::readKittiCalibTr(path);
        break;
    }
  } catch (const lidarloc::InputError&) {
  }
  return 0;
}
