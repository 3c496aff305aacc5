// Locates the real RGB-D data in ../shared/data (outside the repository).
// GROUNDFUSION_DATA overrides the compiled-in default. Tests that need the
// data call GF_REQUIRE_SHARED_DATA(subdir) and skip, saying why, without it.
#pragma once

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdlib>
#include <string>

namespace groundfusion {
namespace test {

inline std::string sharedDataDir() {
  const char* env = std::getenv("GROUNDFUSION_DATA");
  if (env && *env) return env;
#ifdef GF_SHARED_DATA_DIR
  return GF_SHARED_DATA_DIR;
#else
  return "../shared/data";
#endif
}

inline bool isDirectory(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

}  // namespace test
}  // namespace groundfusion

#define GF_REQUIRE_SHARED_DATA(subdir, out_path)                                          \
  do {                                                                                     \
    out_path = ::groundfusion::test::sharedDataDir() + "/" + (subdir);                     \
    if (!::groundfusion::test::isDirectory(out_path)) {                                    \
      GTEST_SKIP() << "real data not found at " << out_path                                \
                   << " (it lives in ../shared/data beside the clone; set GROUNDFUSION_DATA)"; \
    }                                                                                      \
  } while (0)
