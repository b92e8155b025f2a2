#include "dag/glove/pty.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace dag {
namespace glove {
namespace {

[[noreturn]] void Fail(const std::string& what) {
  throw std::runtime_error(what + ": " + std::strerror(errno));
}

}  // namespace

PseudoTerminal::PseudoTerminal(const std::string& link) {
  master_ = posix_openpt(O_RDWR | O_NOCTTY);
  if (master_ < 0) Fail("posix_openpt");
  if (grantpt(master_) != 0 || unlockpt(master_) != 0) {
    const int e = errno;
    ::close(master_);
    errno = e;
    Fail("grantpt/unlockpt");
  }
  const char* name = ptsname(master_);
  if (name == nullptr) {
    const int e = errno;
    ::close(master_);
    errno = e;
    Fail("ptsname");
  }
  slave_path_ = name;
  slave_ = ::open(slave_path_.c_str(), O_RDWR | O_NOCTTY);
  if (slave_ < 0) {
    const int e = errno;
    ::close(master_);
    errno = e;
    Fail("open " + slave_path_);
  }
  termios tio{};
  if (tcgetattr(slave_, &tio) == 0) {
    cfmakeraw(&tio);
    tcsetattr(slave_, TCSANOW, &tio);
  }
  const int flags = fcntl(master_, F_GETFL);
  fcntl(master_, F_SETFL, flags | O_NONBLOCK);
  if (!link.empty()) {
    struct stat st {};
    if (lstat(link.c_str(), &st) == 0) {
      if (!S_ISLNK(st.st_mode)) {
        ::close(slave_);
        ::close(master_);
        throw std::runtime_error(link + " exists and is not a symbolic link");
      }
      ::unlink(link.c_str());
    }
    if (::symlink(slave_path_.c_str(), link.c_str()) != 0) {
      const int e = errno;
      ::close(slave_);
      ::close(master_);
      errno = e;
      Fail("symlink " + link);
    }
    link_ = link;
  }
}

PseudoTerminal::~PseudoTerminal() {
  if (!link_.empty()) {
    char target[4096];
    const ssize_t n = ::readlink(link_.c_str(), target, sizeof(target) - 1);
    if (n > 0) {
      target[n] = '\0';
      if (slave_path_ == target) ::unlink(link_.c_str());
    }
  }
  if (slave_ >= 0) ::close(slave_);
  if (master_ >= 0) ::close(master_);
}

size_t PseudoTerminal::Read(uint8_t* data, size_t n) {
  const ssize_t got = ::read(master_, data, n);
  return got > 0 ? static_cast<size_t>(got) : 0;
}

size_t PseudoTerminal::Write(const uint8_t* data, size_t n) {
  size_t done = 0;
  while (done < n) {
    const ssize_t put = ::write(master_, data + done, n - done);
    if (put <= 0) break;
    done += static_cast<size_t>(put);
  }
  return done;
}

int PseudoTerminal::Wait(double timeout_seconds, int other_fd) const {
  pollfd fds[2] = {{master_, POLLIN, 0}, {other_fd, POLLIN, 0}};
  timespec timeout{};
  if (timeout_seconds > 0.0) {
    const auto us = static_cast<long long>(timeout_seconds * 1e6);
    timeout.tv_sec = static_cast<time_t>(us / 1000000);
    timeout.tv_nsec = static_cast<long>(us % 1000000) * 1000;
  }
  const int n = ::ppoll(fds, other_fd >= 0 ? 2 : 1,
                        timeout_seconds < 0.0 ? nullptr : &timeout, nullptr);
  if (n <= 0) return 0;
  int mask = 0;
  if (fds[0].revents & POLLIN) mask |= 1;
  if (other_fd >= 0 && (fds[1].revents & (POLLIN | POLLHUP))) mask |= 2;
  return mask;
}

}  // namespace glove
}  // namespace dag
