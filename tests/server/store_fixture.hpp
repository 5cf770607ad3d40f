// The run store on its own, for the server tests that need no dem-server process: a
// store in a fresh folder, and run records to put in it.
#pragma once

#include <string>

#include "ids.hpp"
#include "store.hpp"
#include "temp_dir.hpp"

namespace tube::server_test {

// A fresh temporary folder with a store in it, as <folder>/server.db (the name a
// dem-server's data folder gives it).
struct StoreDir {
  test::TempDir dir;
  std::string db = (dir.path() / "server.db").string();
  server::Store store{db};
};

// A run of `kind` for `owner` (spec {"kind": kind}, created now), not stored yet.
inline server::RunRecord make_run(const std::string& owner = "local", const std::string& kind = "radial") {
  server::RunRecord r;
  r.id = server::new_run_id();
  r.owner = owner;
  r.kind = kind;
  r.spec = R"({"kind":")" + kind + R"("})";
  r.engine_spec = r.spec;
  r.created_at = server::now_rfc3339();
  return r;
}

}  // namespace tube::server_test
