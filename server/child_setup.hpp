// What a `dem run` child must not inherit from dem-server, set up between fork() and
// exec() (async-signal-safe calls only).
//
// The server blocks SIGTERM and SIGINT in every thread (one thread takes them with
// sigwait) and ignores SIGPIPE; a blocked mask and ignored dispositions survive
// exec, so without this the engine could not see the SIGTERM of a cancel or a
// graceful stop (it would wait out the grace period and die by SIGKILL without its
// checkpoint) and would not die of a broken pipe. Nor may it keep the server's
// sockets (cpp-httplib does not mark them close-on-exec): a child holding the
// listening socket or a client's connection would keep the port taken or the
// connection open after the server is gone. Any launcher of engine children (local
// fork/exec today) calls prepare_engine_child() first thing in the child.
#pragma once

#include <sys/types.h>

namespace tube::server {

// In the child, right after fork(): its own process group (a cancel signals the
// whole run); `dir` as its working directory; `in`, `out`, `err` as its stdin, stdout and stderr and every other
// descriptor closed; every signal unblocked and at its default disposition; and
// SIGKILL when the server dies (a server killed by -9 reads nothing more, so its
// children must not compute on: a checkpoint written after the last stored history
// row would leave a gap in the history at the resume). Returns false when `server`
// (the parent's pid, taken before fork) is gone already or a descriptor could not
// be set: the child must _exit at once.
bool prepare_engine_child(pid_t server, const char* dir, int in, int out, int err);

}  // namespace tube::server
