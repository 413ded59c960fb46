#include "process_memory.hpp"

#include <malloc.h>

namespace facsmap::cli {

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

} // namespace facsmap::cli
