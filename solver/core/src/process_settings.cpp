#include "facsmap/core/process_settings.hpp"

#include <dlfcn.h>
#include <malloc.h>

#include <cstdlib>

namespace facsmap {

void keepFreedMemory() {
#ifdef M_MMAP_THRESHOLD
    // 1 GiB: only larger blocks keep their own mapping.
    // Setting it also stops glibc's own threshold from moving.
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, -1); // negative: never trim: freed heap stays mapped
    // Grow the heap in 64 MiB steps: fewer brk calls; untouched pages cost nothing.
    mallopt(M_TOP_PAD, 64 << 20);
#endif
}

bool singleThreadedBlas() {
    if (std::getenv("OPENBLAS_NUM_THREADS") != nullptr) {
        return false; // the user's choice
    }
    // Looked up at run time: facsmap links the generic BLAS interface, and which library provides it is the
    // system's choice (Debian's alternatives). OpenBLAS reads its environment before main, so a setenv here is late.
    using SetThreads = void (*)(int);
    if (auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) {
        set(1);
        return true;
    }
    return false;
}

} // namespace facsmap
