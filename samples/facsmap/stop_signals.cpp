#include "stop_signals.hpp"

#include "facsmap/core/partial_outputs.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <thread>

namespace facsmap::cli {
namespace {

int stopPipe[2] = {-1, -1};

// The handler only writes the signal's number to a pipe (async-signal-safe); a thread of its own reads it and does
// the clean-up as ordinary code, where removing files and taking locks is allowed. A handler, not a blocked signal
// mask and sigwait: libraries start threads before main (OpenBLAS's pool), and a process-directed signal goes to
// any thread that does not block it.
extern "C" void onStopSignal(int signal) {
    const int saved = errno;
    const unsigned char number = static_cast<unsigned char>(signal);
    (void)!::write(stopPipe[1], &number, 1);
    errno = saved;
}

void waitForStop() {
    unsigned char number = 0;
    while (::read(stopPipe[0], &number, 1) != 1) {
        if (errno != EINTR) {
            return; // no pipe: nothing to wait for
        }
    }
    const int signal = number;
    const std::size_t removed = removePartialOutputs();
    char name[32];
    const char* abbreviation = sigabbrev_np(signal);
    if (abbreviation != nullptr) {
        std::snprintf(name, sizeof name, "SIG%s", abbreviation);
    } else {
        std::snprintf(name, sizeof name, "signal %d", signal);
    }
    char line[160];
    const int length = std::snprintf(line, sizeof line, "\nfacsmap: stopped by %s; removed %zu partial output%s\n",
                                     name, removed, removed == 1 ? "" : "s");
    if (length > 0) {
        (void)!::write(STDERR_FILENO, line, static_cast<std::size_t>(length));
    }
    ::_exit(128 + signal); // no destructors: other threads are still running
}

} // namespace

void handleStopSignals() {
    if (::pipe2(stopPipe, O_CLOEXEC) != 0) {
        return; // the default actions stay: a stop then leaves the staging directory for the next run to remove
    }
    struct sigaction action {};
    action.sa_handler = onStopSignal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART;
    int handled = 0;
    for (const int signal : {SIGINT, SIGTERM, SIGHUP}) {
        // A signal the parent set to be ignored stays ignored (nohup's SIGHUP, SIGINT of a shell's background job).
        struct sigaction current {};
        if (sigaction(signal, nullptr, &current) == 0 && current.sa_handler == SIG_IGN) {
            continue;
        }
        handled += sigaction(signal, &action, nullptr) == 0 ? 1 : 0;
    }
    if (handled > 0) {
        std::thread(waitForStop).detach();
    }
}

} // namespace facsmap::cli
