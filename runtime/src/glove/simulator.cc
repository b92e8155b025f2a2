#include "dag/glove/simulator.h"

#include <unistd.h>

#include <sstream>

namespace dag {
namespace glove {

Simulator::Simulator(const Model& hand, std::vector<Pose> poses,
                     Calibration truth, SimulatorOptions options)
    : wearer_(hand, std::move(poses), truth, options.wearer),
      unit_({truth.sensors, options.rate_hz, kDefaultBaud, true},
            [this](double t, std::vector<uint8_t>* raw) { wearer_.Raw(t, raw); }),
      server_(&unit_, options.link, options.faults, options.speed) {}

bool Simulator::Command(const std::string& line, std::ostream& out,
                        std::ostream& err) {
  std::istringstream words(line);
  std::string verb, name, extra;
  words >> verb >> name >> extra;
  if (verb.empty()) return true;
  if (verb == "quit" && name.empty()) return false;
  if (verb == "pose" && !name.empty() && extra.empty()) {
    try {
      wearer_.TakePose(name, server_.Now());
      out << "pose " << name << std::endl;
    } catch (const std::invalid_argument& e) {
      err << "glove-sim: " << e.what() << std::endl;
    }
    return true;
  }
  err << "glove-sim: unknown command '" << line
      << "' (commands: pose NAME, quit)" << std::endl;
  return true;
}

void Simulator::Run(int input_fd, std::ostream& out, std::ostream& err) {
  std::string pending;
  char buffer[256];
  while (server_.Serve(1e300, input_fd)) {
    const ssize_t n = ::read(input_fd, buffer, sizeof(buffer));
    if (n <= 0) return;  // the end of the input
    pending.append(buffer, static_cast<size_t>(n));
    size_t end;
    while ((end = pending.find('\n')) != std::string::npos) {
      const std::string line = pending.substr(0, end);
      pending.erase(0, end + 1);
      if (!Command(line, out, err)) return;
    }
  }
}

}  // namespace glove
}  // namespace dag
