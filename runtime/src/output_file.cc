#include "dag/output_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <mutex>

namespace dag {

namespace {

// The temporaries that exist now, removed by the handler of a signal that
// ends the program (an interrupted run leaves no ".NAME.partPID" behind).
// Fixed storage: the handler may only read memory and call unlink(2).
constexpr int kSlots = 64;
constexpr size_t kPathMax = 4096;
char temp_paths[kSlots][kPathMax];
std::atomic<int> slot_state[kSlots];  // 0 free, 1 being filled, 2 a temporary
constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};

extern "C" void RemoveTemporaries(int sig) {
  for (int i = 0; i < kSlots; ++i) {
    if (slot_state[i].load() == 2) unlink(temp_paths[i]);
  }
  signal(sig, SIG_DFL);
  raise(sig);
}

void InstallHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int sig : kSignals) {
      struct sigaction old;
      // A program with a handler of its own keeps it.
      if (sigaction(sig, nullptr, &old) != 0 || old.sa_handler != SIG_DFL ||
          (old.sa_flags & SA_SIGINFO) != 0) {
        continue;
      }
      struct sigaction sa;
      std::memset(&sa, 0, sizeof sa);
      sa.sa_handler = RemoveTemporaries;
      sigemptyset(&sa.sa_mask);
      sigaction(sig, &sa, nullptr);
    }
  });
}

int Register(const std::string& path) {
  if (path.size() >= kPathMax) return -1;
  InstallHandlers();
  for (int i = 0; i < kSlots; ++i) {
    int free = 0;
    if (slot_state[i].compare_exchange_strong(free, 1)) {
      std::memcpy(temp_paths[i], path.c_str(), path.size() + 1);
      slot_state[i].store(2);
      return i;
    }
  }
  return -1;  // more temporaries than slots: still removed unless a signal
}

void Unregister(int slot) {
  if (slot >= 0) slot_state[slot].store(0);
}

std::string Directory(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string FileName(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

std::string Extension(const std::string& path) {
  const std::string name = FileName(path);
  const size_t dot = name.find_last_of('.');
  if (dot == std::string::npos || dot == 0) return "";
  std::string ext = name.substr(dot);
  for (char& c : ext)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

OutputFile::OutputFile(std::string path) : path_(std::move(path)) {
  if (path_ == "-") {
    kind_ = Kind::kStdout;
    return;
  }
  if (path_.empty()) throw OutputError("an output needs a file name");
  target_ = path_;
  for (int hops = 0;; ++hops) {
    if (hops == 40) Fail("cannot write", ELOOP);
    struct stat st;
    if (lstat(target_.c_str(), &st) != 0) {
      if (errno != ENOENT) Fail("cannot write", errno);
      break;  // a new file
    }
    if (S_ISLNK(st.st_mode)) {
      char link[kPathMax];
      const ssize_t n = readlink(target_.c_str(), link, sizeof link - 1);
      if (n < 0) Fail("cannot write", errno);
      link[n] = '\0';
      target_ =
          link[0] == '/' ? std::string(link) : Directory(target_) + "/" + link;
      continue;
    }
    if (S_ISDIR(st.st_mode)) Fail("cannot write", EISDIR);
    if (!S_ISREG(st.st_mode)) {
      kind_ = Kind::kInPlace;
      if (access(target_.c_str(), W_OK) != 0) Fail("cannot write", errno);
      return;
    }
    if (access(target_.c_str(), W_OK) != 0) Fail("cannot write", errno);
    mode_ = static_cast<int>(st.st_mode & 07777);
    break;
  }
  const std::string dir = Directory(target_);
  struct stat st;
  if (stat(dir.c_str(), &st) != 0) {
    throw OutputError("cannot write " + path_ + ": no directory " + dir);
  }
  if (!S_ISDIR(st.st_mode)) Fail("cannot write", ENOTDIR);
  if (access(dir.c_str(), W_OK | X_OK) != 0) {
    throw OutputError("cannot write " + path_ + ": the directory " + dir +
                      " may not be written (" + std::strerror(errno) + ")");
  }
  const std::string ext = Extension(target_);
  temp_ = dir + "/." + FileName(target_) + ".part" + std::to_string(getpid());
  // Several outputs of one program may share a target's name (refused by the
  // program) but never a temporary.
  static std::atomic<int> serial{0};
  temp_ += "." + std::to_string(serial++) + ext;
}

OutputFile::~OutputFile() {
  if (fd_ >= 0 && kind_ != Kind::kStdout) close(fd_);
  if (!link_.empty()) unlink(link_.c_str());
  if (kind_ == Kind::kRename && !committed_ && !temp_.empty()) {
    unlink(temp_.c_str());
  }
  Unregister(slot_);
}

void OutputFile::Fail(const std::string& what, int error) {
  throw OutputError(what + " " + path_ + ": " + std::strerror(error));
}

const std::string& OutputFile::WriterPath() {
  if (kind_ == Kind::kRename) {
    if (slot_ < 0) slot_ = Register(temp_);
    return temp_;
  }
  // A writer that goes by the extension (cv::VideoWriter) gets the device or
  // FIFO through a symlink that has the name's extension ("overlay.avi" ->
  // /dev/null), in the temporary directory, removed as a temporary is.
  const std::string ext = Extension(path_);
  if (kind_ == Kind::kInPlace && !ext.empty() && Extension(target_) != ext) {
    if (link_.empty()) {
      const char* tmp = std::getenv("TMPDIR");
      static std::atomic<int> serial{0};
      const std::string link =
          std::string(tmp != nullptr && *tmp ? tmp : "/tmp") + "/.dag-output." +
          std::to_string(getpid()) + "." + std::to_string(serial++) + ext;
      unlink(link.c_str());
      if (symlink(target_.c_str(), link.c_str()) != 0)
        Fail("cannot write", errno);
      link_ = link;
      slot_ = Register(link_);
    }
    return link_;
  }
  return target_;
}

void OutputFile::Open() {
  switch (kind_) {
    case Kind::kStdout:
      fd_ = STDOUT_FILENO;
      return;
    case Kind::kInPlace:
      // O_TRUNC means nothing to a device or a FIFO; a FIFO's open waits for
      // its reader, as a FIFO's writer should.
      fd_ = open(target_.c_str(), O_WRONLY | O_CLOEXEC);
      break;
    case Kind::kRename:
      if (slot_ < 0) slot_ = Register(temp_);
      fd_ = open(temp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
      if (fd_ >= 0 && mode_ >= 0) fchmod(fd_, static_cast<mode_t>(mode_));
      break;
  }
  if (fd_ < 0) Fail("cannot write", errno);
}

void OutputFile::Write(std::string_view bytes) {
  if (committed_) throw OutputError(path_ + ": written after it was finished");
  if (fd_ < 0) Open();
  while (!bytes.empty()) {
    const ssize_t n = write(fd_, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      const int error = errno;
      if (kind_ == Kind::kRename) {
        close(fd_);
        fd_ = -1;
        unlink(temp_.c_str());
      }
      Fail("cannot write", error);
    }
    bytes.remove_prefix(static_cast<size_t>(n));
  }
}

void OutputFile::Commit() {
  if (committed_) return;
  if (kind_ == Kind::kStdout) {
    committed_ = true;
    return;
  }
  if (fd_ >= 0) {
    const int fd = fd_;
    fd_ = -1;
    if (close(fd) != 0) {
      const int error = errno;
      if (kind_ == Kind::kRename) unlink(temp_.c_str());
      Fail("cannot write", error);
    }
  } else if (kind_ == Kind::kRename && slot_ < 0) {
    Open();  // nothing was written: an empty file
    Commit();
    return;
  }
  if (!link_.empty()) {
    unlink(link_.c_str());
    link_.clear();
    Unregister(slot_);
    slot_ = -1;
  }
  if (kind_ == Kind::kRename) {
    if (rename(temp_.c_str(), target_.c_str()) != 0) {
      const int error = errno;
      unlink(temp_.c_str());
      Fail("cannot write", error);
    }
    if (mode_ >= 0) chmod(target_.c_str(), static_cast<mode_t>(mode_));
    Unregister(slot_);
    slot_ = -1;
  }
  committed_ = true;
}

void CheckOutputFile(const std::string& path) { OutputFile checked(path); }

void WriteOutputFile(const std::string& path, std::string_view bytes) {
  OutputFile file(path);
  file.Write(bytes);
  file.Commit();
}

}  // namespace dag
