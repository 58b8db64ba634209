#pragma once
// How lidarloc's processes ask glibc to allocate. Each scan allocates and frees buffers
// of a few megabytes (file bytes, clouds, decompressed data). By default glibc maps each
// such buffer fresh from the kernel (its threshold only rises past a size once a larger
// block was freed) and returns it when freed, so every scan paid page faults and the
// kernel's zeroing again: a third of reading a binary_compressed PCD, and more from a
// read-ahead thread. Called at the start of main().
namespace lidarloc {

// Blocks under 32 MB come from the heap, and up to 64 MB of freed heap is kept for reuse.
void keepScanSizedAllocations();

}  // namespace lidarloc
