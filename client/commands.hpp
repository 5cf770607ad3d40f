#pragma once
// demctl's commands over a Transport (DESIGN.md section 6). Output goes to the streams
// of an Io, so the unit tests run whole commands against a scripted server.

#include <functional>
#include <iosfwd>

#include "args.hpp"
#include "transport.hpp"

namespace tube::client {

struct Io {
  std::istream& in;       // `submit -` reads the spec here
  std::ostream& out;      // data: ids, tables, JSON, CSV, logs
  std::ostream& err;      // messages and the progress bar
  bool err_is_terminal = false;
  std::function<void(double seconds)> sleep;  // between reconnects and polls
  // Seconds on a steady clock (how long the server has been away); empty: the
  // time slept, which is what the unit tests' scripted servers take.
  std::function<double()> now = {};
};

// Runs a parsed command (not --help / --version) and returns its exit code (problem.hpp).
// TransportError escapes (demctl_main turns it into exit code 7).
int run_command(const Args& args, Transport& transport, Io& io);

// The whole program: parse, connect, run, map every failure to its exit code.
int demctl_main(int argc, char** argv);

}  // namespace tube::client
