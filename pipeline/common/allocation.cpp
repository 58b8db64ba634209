#include "pipeline/common/allocation.h"

#include <malloc.h>

namespace lidarloc {

void keepScanSizedAllocations() {
  // Best effort: an allocator that ignores these only costs speed.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest allowed value on 64-bit
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
}

}  // namespace lidarloc
