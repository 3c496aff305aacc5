// Helpers shared by the core gtests.
#pragma once

#include <ftw.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace groundfusion_camera {
namespace testing {

/// A directory under $TMPDIR (or /tmp) removed with everything in it at the end.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::getenv("TMPDIR") ? std::string(std::getenv("TMPDIR")) : std::string("/tmp")) +
                       "/gf_camera_test_XXXXXX";
    path_ = ::mkdtemp(tmpl.data()) ? tmpl : std::string();
  }
  ~TempDir() {
    // nftw, not std::filesystem (which GCC 9, Ubuntu 20.04's, links separately).
    if (!path_.empty()) {
      ::nftw(
          path_.c_str(), [](const char* p, const struct stat*, int, struct FTW*) { return std::remove(p); }, 16,
          FTW_DEPTH | FTW_PHYS);
    }
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  /// Writes `text` into `name` and returns its path.
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(file(name)) << text;
    return file(name);
  }

 private:
  std::string path_;
};

inline std::string dataFile(const std::string& name) { return std::string(GF_CAMERA_TEST_DATA_DIR) + "/" + name; }

}  // namespace testing
}  // namespace groundfusion_camera
