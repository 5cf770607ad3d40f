// Files for tests: a fresh directory under the system's temporary folder, removed
// when the object goes out of scope (kept when TUBE_KEEP_TEST_DIRS is set, to look
// at the files afterwards), and whole-file reads. Shared by the unit, integration
// and server tests (tests/CMakeLists.txt puts tests/common on their include path).
#pragma once

#include <stdlib.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tube::test {

namespace fs = std::filesystem;

class TempDir {
 public:
  // The directory is named <prefix>-XXXXXX (mkdtemp), so a kept one says whose it is.
  explicit TempDir(const std::string& prefix = "tube-test") {
    std::string tmpl = (fs::temp_directory_path() / (prefix + "-XXXXXX")).string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed: " + std::string(std::strerror(errno)));
    path_ = tmpl;
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() {
    if (std::getenv("TUBE_KEEP_TEST_DIRS")) return;
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }
  // The path of `name` in the directory, as a string (for APIs taking one).
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

// The whole file (binary); empty when it cannot be read.
inline std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

}  // namespace tube::test
