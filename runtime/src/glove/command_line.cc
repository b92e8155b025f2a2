#include "dag/glove/command_line.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace dag {
namespace glove {

std::string SerialPortProblem(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) {
    return errno == ENOENT ? "no such file (is the glove's interface unit "
                             "connected, or glove-sim running?)"
                           : std::strerror(errno);
  }
  if (S_ISREG(st.st_mode)) return "a regular file, not a serial port";
  if (S_ISDIR(st.st_mode)) return "a directory, not a serial port";
  if (!S_ISCHR(st.st_mode)) return "not a serial port (not a character device)";
  const int fd = open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return std::string("cannot open it: ") + std::strerror(errno);
  const bool tty = isatty(fd) != 0;
  const int error = errno;
  close(fd);
  if (!tty) {
    return std::string("not a serial port (") + std::strerror(error) + ")";
  }
  return "";
}

}  // namespace glove
}  // namespace dag
