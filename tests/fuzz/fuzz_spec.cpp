// libFuzzer: the run-spec parser and validator (engine/spec/parse.hpp) on any
// text. Its contract: a RunSpec, or a SpecError whose every issue has a message;
// never another exception, a crash, a hang or an unbounded allocation.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "spec/parse.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const tube::RunSpec spec = tube::parse_spec(text);
    // What `dem validate` prints and the server stores.
    (void)spec.resolved.dump();
  } catch (const tube::SpecError& e) {
    if (e.issues().empty()) std::abort();
    for (const tube::SpecIssue& i : e.issues())
      if (i.message.empty()) std::abort();
    (void)tube::issues_to_json(e.issues()).dump();  // the 422's errors
  }
  return 0;
}
