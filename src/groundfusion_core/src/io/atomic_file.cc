#include "groundfusion_core/io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace groundfusion {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what, int err) {
  throw std::runtime_error(path + ": " + what + " (" + std::strerror(err) + ")");
}

}  // namespace

void writeFileAtomically(const std::string& path, const std::string& contents) {
  if (path.empty()) throw std::runtime_error("writeFileAtomically: empty path");
  // mkstemp needs a writable template: "<path>.tmp.XXXXXX" in the same folder,
  // so that rename() stays on one file system and is atomic.
  std::string name = path + ".tmp.XXXXXX";
  std::vector<char> templ(name.begin(), name.end());
  templ.push_back('\0');
  const int fd = mkstemp(templ.data());
  if (fd < 0) fail(path, "cannot create a temporary file beside it", errno);
  const std::string temp(templ.data());

  auto abort_with = [&](const std::string& what, int err) {
    ::close(fd);
    ::unlink(temp.c_str());
    fail(path, what, err);
  };
  if (::fchmod(fd, 0644) != 0) abort_with("cannot set permissions of " + temp, errno);
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      abort_with("cannot write " + temp, errno);
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) abort_with("cannot flush " + temp, errno);
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    fail(path, "cannot close " + temp, err);
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    fail(path, "cannot rename " + temp + " onto it", err);
  }
}

}  // namespace groundfusion
