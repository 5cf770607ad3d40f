#include "child_setup.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

namespace tube::server {

bool prepare_engine_child(pid_t server, const char* dir, int in, int out, int err) {
  ::setpgid(0, 0);
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  // Handlers are reset by exec anyway; ignored signals are not. SIGKILL and SIGSTOP
  // cannot be changed (sigaction fails for them, harmlessly).
  for (int sig = 1; sig < NSIG; ++sig) ::sigaction(sig, &dfl, nullptr);
  sigset_t none;
  sigemptyset(&none);
  ::sigprocmask(SIG_SETMASK, &none, nullptr);
  // The death signal follows the thread that forked (a long-lived worker thread of
  // the server); the getppid check closes the race where the server died before
  // prctl ran.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != server) return false;
  if (::chdir(dir) != 0) return false;
  if (::dup2(in, 0) < 0 || ::dup2(out, 1) < 0 || ::dup2(err, 2) < 0) return false;
  ::close_range(3, ~0U, 0);
  return true;
}

}  // namespace tube::server
