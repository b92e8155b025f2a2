// A pseudo-terminal whose slave a serial-port program opens like a device, and
// whose master the simulator reads and writes. Optionally a symbolic link to
// the slave at a chosen path (glove-sim --link PATH).
#ifndef DAG_GLOVE_PTY_H_
#define DAG_GLOVE_PTY_H_

#include <cstddef>
#include <cstdint>
#include <string>

namespace dag {
namespace glove {

class PseudoTerminal {
 public:
  // Opens a master (non-blocking) and sets the slave raw (no echo, no line
  // discipline), holding a slave descriptor open so that the master does not
  // see a hang-up while no program has the port open. With a non-empty
  // `link`, makes `link` a symbolic link to the slave (replacing an existing
  // link, never a regular file). Throws std::runtime_error with the reason.
  explicit PseudoTerminal(const std::string& link = "");
  // Removes the link (if it still points to this slave) and closes.
  ~PseudoTerminal();
  PseudoTerminal(const PseudoTerminal&) = delete;
  PseudoTerminal& operator=(const PseudoTerminal&) = delete;

  const std::string& slave_path() const { return slave_path_; }
  const std::string& link() const { return link_; }
  int master_fd() const { return master_; }

  // Non-blocking: what is there (at most n bytes), 0 when nothing is.
  size_t Read(uint8_t* data, size_t n);
  // Writes as much as the terminal takes without blocking; returns the count.
  size_t Write(const uint8_t* data, size_t n);
  // Waits up to timeout_seconds (to the microsecond; negative: forever) until
  // the master is readable or `other_fd` (if >= 0) is; returns a bit mask: 1
  // master, 2 other.
  int Wait(double timeout_seconds, int other_fd = -1) const;

 private:
  int master_ = -1;
  int slave_ = -1;
  std::string slave_path_;
  std::string link_;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_PTY_H_
