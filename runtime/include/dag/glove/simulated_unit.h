// A CyberGlove interface unit in software: the protocol of dag/glove/protocol.h
// as a state machine over bytes and time, with no I/O of its own. glove-sim
// puts it behind a pseudo-terminal (dag/glove/pty.h); tests drive it directly.
#ifndef DAG_GLOVE_SIMULATED_UNIT_H_
#define DAG_GLOVE_SIMULATED_UNIT_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dag/glove/protocol.h"

namespace dag {
namespace glove {

class SimulatedUnit {
 public:
  struct Options {
    int sensors = 22;         // 18 or 22
    double rate_hz = 100.0;   // streaming rate until a 'T' command changes it
    int baud = kDefaultBaud;  // a period shorter than one record takes: 'es'
    bool right_handed = true;
  };
  // The sensor bytes at time t (seconds): one per sensor, 1..254.
  using SensorSource = std::function<void(double t, std::vector<uint8_t>* raw)>;

  // Throws std::invalid_argument for a sensor count other than 18 or 22 or a
  // rate that is not positive.
  SimulatedUnit(Options options, SensorSource source);

  // Bytes from the host arriving at time t; the replies go to *out.
  void Receive(const uint8_t* data, size_t n, double t,
               std::vector<uint8_t>* out);
  // Everything due by time t (streamed records, a restart's 0x00).
  void Advance(double t, std::vector<uint8_t>* out);
  // When the next thing is due; +infinity when nothing is.
  double NextEventTime() const;

  // The glove on the interface unit: unplugged, samples are 'eg' errors. May
  // be called from another thread than the one serving the unit.
  void set_plugged_in(bool plugged_in) { plugged_in_ = plugged_in; }
  bool plugged_in() const { return plugged_in_; }

  bool streaming() const { return streaming_; }
  bool restarting() const { return restart_done_ >= 0.0; }
  double period() const { return period_; }
  const RecordFormat& format() const { return format_; }
  bool filter() const { return filter_; }
  // Host bytes ignored while streaming or restarting.
  int64_t ignored_bytes() const { return ignored_bytes_; }

  // The reply to '?i'.
  std::string InfoText() const;

 private:
  // Handles the complete command at the front of pending_, if there is one;
  // false when more bytes are needed.
  bool HandleCommand(double t, std::vector<uint8_t>* out);
  void Sample(uint8_t lead, double t, std::vector<uint8_t>* out);
  void ResetSettings();

  Options options_;
  SensorSource source_;
  RecordFormat format_;
  double period_ = 0.01;
  bool filter_ = false;
  std::atomic<bool> plugged_in_{true};
  bool streaming_ = false;
  double next_record_ = 0.0;
  double restart_done_ = -1.0;  // when a restart's 0x00 is due, or -1
  double clock_start_ = 0.0;    // the timestamp's zero
  std::vector<uint8_t> pending_;
  std::vector<uint8_t> raw_;
  int64_t ignored_bytes_ = 0;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_SIMULATED_UNIT_H_
