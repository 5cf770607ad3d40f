#pragma once

namespace tube {
// The `dem` command line (DESIGN.md section 5):
//   dem run SPEC.json --out DIR [--threads N] [--run-id ID]
//   dem validate SPEC.json
//   dem version
// Exit codes: 0 success; 1 the run failed (physics or I/O; message on stderr and
// an {"type":"error"} line on stdout); 2 usage error; 3 invalid spec (400/422-like:
// every error with its JSON pointer).
int dem_main(int argc, char** argv);
}  // namespace tube
