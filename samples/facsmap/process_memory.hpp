#pragma once
// Allocator settings of the facsmap process (the CLI owns its process; the libraries never touch these).

namespace facsmap::cli {

/// Keeps memory the process freed for its next allocations instead of returning it to the kernel.
///
/// Why: on the virtual machines facsmap is built and benchmarked on, the first touch of a fresh 4 KiB page costs about
/// 20 us (100 MB of fresh memory: ~500 ms to touch, ~9 ms to touch again). glibc serves every block over its mmap
/// threshold (128 KiB at first, at most 32 MiB) with fresh pages and unmaps it on free, so a loop that allocates a
/// 10 MB workspace per call pays the faults on every call. Back-to-back A/B runs of `facsmap bench transfer --quick`
/// on a loaded 2-core VM: all 35 AUs 547 -> 110 ms and 425 -> 220 ms, build + factor 88 -> 34 ms. With large blocks served from the heap and no trimming, a freed block is reused, already faulted in.
/// The cost is resident memory the process keeps until it exits, bounded by its own peak.
void keepFreedMemory();

} // namespace facsmap::cli
