// A SimulatedUnit served on a pseudo-terminal in real time, with the faults a
// real link has: dropped bytes, garbage between records, the glove unplugged
// from the unit for a while, the serial link itself lost for a while (the
// pseudo-terminal closed and made anew behind the same link path).
#ifndef DAG_GLOVE_UNIT_SERVER_H_
#define DAG_GLOVE_UNIT_SERVER_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "dag/glove/pty.h"
#include "dag/glove/simulated_unit.h"

namespace dag {
namespace glove {

struct Faults {
  double drop_bytes = 0.0;  // probability that a byte to the host is lost
  double garbage = 0.0;     // probability of random bytes before a record
  // Every `unplug_every` seconds the glove comes off the unit for
  // `unplug_for` seconds (0: never).
  double unplug_every = 0.0;
  double unplug_for = 0.0;
  // The same for the serial link (0: never).
  double disconnect_every = 0.0;
  double disconnect_for = 0.0;
  uint32_t seed = 1;
};

// Parses "EVERY:FOR" (seconds, both positive) for the periodic faults; throws
// std::invalid_argument naming the option otherwise.
void ParsePeriodicFault(const std::string& option, const std::string& text,
                        double* every, double* duration);

class UnitServer {
 public:
  // Opens the pseudo-terminal (linked at `link` when not empty). The unit must
  // outlive the server. `speed` > 0: the unit's clock runs that many times as
  // fast as the host's (1: real time; the tests run the protocol faster, with
  // every period, the faults' schedules and the wearer's motion in the unit's
  // seconds). Throws std::runtime_error when the terminal cannot be made,
  // std::invalid_argument for a speed that is not positive.
  UnitServer(SimulatedUnit* unit, std::string link, Faults faults,
             double speed = 1.0);

  // Seconds since the server started on the unit's clock.
  double Now() const;
  double speed() const { return speed_; }
  // Serves until the unit's clock reaches `until`, Stop() is called, or
  // `other_fd` (when >= 0, e.g. stdin) has input; returns true in the last
  // case.
  bool Serve(double until, int other_fd = -1);
  void Stop() { stop_ = true; }

  // The slave's path (changes after a simulated disconnect).
  std::string slave_path() const;
  bool connected() const { return pty_ != nullptr; }
  int64_t bytes_dropped() const { return bytes_dropped_; }
  int64_t garbage_bytes() const { return garbage_bytes_; }

 private:
  void Output(const std::vector<uint8_t>& bytes);
  void ApplySchedule(double t);

  SimulatedUnit* unit_;
  std::string link_;
  Faults faults_;
  std::unique_ptr<PseudoTerminal> pty_;
  double start_;
  double speed_;
  std::mt19937 rng_;
  std::atomic<bool> stop_{false};
  int64_t bytes_dropped_ = 0;
  int64_t garbage_bytes_ = 0;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_UNIT_SERVER_H_
