#pragma once
// `demctl summary ID [--all]`: a run's summary as a table with the unit and the
// meaning of every field, from the server's contract (GET /quantities, the file
// schemas/quantities.json): what the run measured first, then what was run; the
// internals (time step, neighbour lists, speed) with --all.

#include "args.hpp"
#include "commands.hpp"
#include "transport.hpp"

namespace tube::client {

int summary_command(const Args& a, Transport& t, Io& io);

}  // namespace tube::client
