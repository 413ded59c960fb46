#pragma once
// What the long-run tests read of their own process: the resident set (/proc/self/statm) and the minor page faults.

#include <sys/resource.h>
#include <unistd.h>

#include <fstream>

namespace facsmap::test {

/// Resident bytes of this process (/proc/self/statm, second field, in pages).
inline double residentBytes() {
    std::ifstream statm("/proc/self/statm");
    long long pages = 0;
    long long resident = 0;
    statm >> pages >> resident;
    return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE));
}

/// Minor page faults of this process so far (getrusage).
inline long minorFaults() {
    rusage usage{};
    ::getrusage(RUSAGE_SELF, &usage);
    return usage.ru_minflt;
}

} // namespace facsmap::test
