// glove-sim as a library: the simulated interface unit (SimulatedUnit) served
// on a pseudo-terminal (UnitServer) with the sensor bytes of a simulated
// wearer (Wearer), driven by command lines:
//   pose NAME    the wearer takes a pose of the protocol
//   quit         ends the simulation (so does the end of the input)
#ifndef DAG_GLOVE_SIMULATOR_H_
#define DAG_GLOVE_SIMULATOR_H_

#include <cstdio>
#include <ostream>
#include <string>
#include <vector>

#include "dag/glove/calibration.h"
#include "dag/glove/poses.h"
#include "dag/glove/simulated_unit.h"
#include "dag/glove/unit_server.h"
#include "dag/glove/wearer.h"
#include "dag/model.h"

namespace dag {
namespace glove {

struct SimulatorOptions {
  std::string link;  // the pseudo-terminal's slave is linked here
  double rate_hz = 100.0;
  // The unit's clock against the host's (UnitServer): 1 is real time.
  double speed = 1.0;
  Faults faults;
  Wearer::Options wearer;
  // Bytes the unit adds after the status byte (SimulatedUnit::Options).
  int extra_bytes = 0;
  // When not empty, every record the unit sends is written here, one line
  // each, as it is sent (before the line's faults):
  //   <unit seconds> <lead> <error code or -> <ticks> <status> <raw...>
  std::string sent_log;
};

class Simulator {
 public:
  // The truth's sensor count is the glove's (18 or 22). Throws what the parts
  // throw (std::runtime_error when the pseudo-terminal cannot be made).
  Simulator(const Model& hand, std::vector<Pose> poses, Calibration truth,
            SimulatorOptions options);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  // The slave the link points to.
  std::string slave_path() const { return server_.slave_path(); }

  // Serves the glove and reads command lines from `input_fd` until "quit",
  // the end of the input or Stop(); acknowledges each command on `out` ("pose
  // fist"), reports mistakes on `err` and goes on.
  void Run(int input_fd, std::ostream& out, std::ostream& err);
  // From another thread or a signal handler.
  void Stop() { server_.Stop(); }

  // One command; false for "quit".
  bool Command(const std::string& line, std::ostream& out, std::ostream& err);

  Wearer& wearer() { return wearer_; }
  SimulatedUnit& unit() { return unit_; }
  UnitServer& server() { return server_; }

 private:
  Wearer wearer_;
  std::FILE* sent_log_ = nullptr;
  SimulatedUnit unit_;
  UnitServer server_;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_SIMULATOR_H_
