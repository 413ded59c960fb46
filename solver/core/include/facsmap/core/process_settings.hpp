#pragma once
/// @file
/// Process-wide settings a host application may opt into, once, at start. The libraries never change them on their
/// own (they are the host's process); the facsmap CLI calls both (samples/facsmap/main.cpp). Measured effects are in
/// docs/tuning.md.

namespace facsmap {

/// Keeps memory the process freed for its next allocations instead of returning it to the kernel.
///
/// Why: on the virtual machines facsmap is built and benchmarked on, the first touch of a fresh 4 KiB page costs about
/// 20 us (100 MB of fresh memory: ~500 ms to touch, ~9 ms to touch again). glibc serves every block over its mmap
/// threshold (128 KiB at first, at most 32 MiB) with fresh pages and unmaps it on free, so a loop that allocates a
/// 10 MB workspace per call pays the faults on every call: all 35 AUs of a transfer took 2-5x longer (docs/tuning.md).
/// The cost is resident memory the process keeps until it exits, bounded by its own peak. glibc only (mallopt);
/// elsewhere it does nothing.
void keepFreedMemory();

/// Runs OpenBLAS (CHOLMOD's BLAS where the Debian alternative points at it) on one thread unless the user set
/// OPENBLAS_NUM_THREADS. Does nothing with another BLAS; returns whether OpenBLAS was found and set.
///
/// Why: the sparse factorisations here are of ~45k unknowns with small supernodes; OpenBLAS's threads then spend
/// their time spinning in sched_yield between calls and take a core from facsmap's own parallel loops (conform and
/// the whole transfer 6-14% slower on 2 cores; 100 transfers of a small face in one process 2.9x slower).
/// It also keeps results independent of the core count: OpenBLAS splits its work by thread, and a rig made with two
/// BLAS threads differs (md5) from one made with one. (OpenBLAS also picks its kernels by CPU model, so bit-identical
/// results across CPU models are not promised by this alone.)
bool singleThreadedBlas();

} // namespace facsmap
