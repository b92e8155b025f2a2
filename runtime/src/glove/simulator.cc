#include "dag/glove/simulator.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace dag {
namespace glove {

Simulator::Simulator(const Model& hand, std::vector<Pose> poses,
                     Calibration truth, SimulatorOptions options)
    : wearer_(hand, std::move(poses), truth, options.wearer),
      unit_({truth.sensors, options.rate_hz, kDefaultBaud, true,
             options.extra_bytes},
            [this](double t, std::vector<uint8_t>* raw) { wearer_.Raw(t, raw); }),
      server_(&unit_, options.link, options.faults, options.speed) {
  if (options.sent_log.empty()) return;
  sent_log_ = std::fopen(options.sent_log.c_str(), "w");
  if (sent_log_ == nullptr) {
    throw std::runtime_error("cannot write " + options.sent_log + ": " +
                             std::strerror(errno));
  }
  unit_.set_record_observer([this](double t, const Record& r) {
    std::fprintf(sent_log_, "%.6f %c %c %u %u", t, r.lead,
                 r.error != 0 ? r.error : '-', r.ticks, r.status);
    for (uint8_t v : r.raw) std::fprintf(sent_log_, " %u", v);
    std::fputc('\n', sent_log_);
    std::fflush(sent_log_);
  });
}

Simulator::~Simulator() {
  unit_.set_record_observer(nullptr);
  if (sent_log_ != nullptr) std::fclose(sent_log_);
}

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
