// A CyberGlove interface unit in software: the protocol of dag/glove/protocol.h
// as a state machine over bytes and time, with no I/O of its own. glove-sim
// puts it behind a pseudo-terminal (dag/glove/pty.h); tests drive it directly.
//
// It answers what real clients send (design/cyberglove.md, "What real clients
// send and expect"): every setting in its binary form ('T' w1 w2, 'F' v, 'U' v,
// 'D' v, 'M' b0 b1 b2) and its ASCII form ("t 1152 1\r", "f 0\r", ...), the
// queries '?S' '?G' '?R' '?i' '?K' '?P' '?N' 'N' '?U' '?D' '?F' '?T', both stop
// forms (0x03 and "^c"), the restart's "\r\n" 0x00, the zero sample period, and
// errors inside records.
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
    int baud = kDefaultBaud;  // how fast records can go: the zero period, 'es'
    bool right_handed = true;
    // Bytes the unit adds after the status byte (0..kMaxExtraBytes), as some
    // units do; sent only while the status byte is on.
    int extra_bytes = 0;
  };
  // The sensor bytes at time t (seconds): one per sensor, 1..254.
  using SensorSource = std::function<void(double t, std::vector<uint8_t>* raw)>;
  // Each record as the unit sends it, at its time (before any fault of the
  // line): the sensor bytes of every sensor enabled, ticks and status as they
  // are (or would be) sent, the error code (0 for none).
  using RecordObserver = std::function<void(double t, const Record& record)>;

  // Throws std::invalid_argument for a sensor count other than 18 or 22, a
  // rate that is not positive or extra bytes outside 0..kMaxExtraBytes.
  SimulatedUnit(Options options, SensorSource source);

  void set_record_observer(RecordObserver observer) {
    observer_ = std::move(observer);
  }

  // Bytes from the host arriving at time t; the replies go to *out.
  void Receive(const uint8_t* data, size_t n, double t,
               std::vector<uint8_t>* out);
  // Everything due by time t (streamed records, a restart's reply).
  void Advance(double t, std::vector<uint8_t>* out);
  // When the next thing is due; +infinity when nothing is.
  double NextEventTime() const;

  // The glove on the interface unit: unplugged, records end in 'eg'. May be
  // called from another thread than the one serving the unit.
  void set_plugged_in(bool plugged_in) { plugged_in_ = plugged_in; }
  bool plugged_in() const { return plugged_in_; }

  bool streaming() const { return streaming_; }
  bool restarting() const { return restart_done_ >= 0.0; }
  // The period set by 'T' (0: as fast as the line carries records).
  double period() const { return period_; }
  // Seconds between streamed records: the period, but never less than a
  // record takes on the line at the unit's baud.
  double RecordInterval() const;
  const RecordFormat& format() const { return format_; }
  bool filter() const { return filter_; }
  uint32_t sensor_mask() const { return mask_; }
  // Host bytes ignored while streaming or restarting.
  int64_t ignored_bytes() const { return ignored_bytes_; }

  // The reply to '?i'.
  std::string InfoText() const;

 private:
  // Handles the complete command at the front of pending_, if there is one;
  // false when more bytes are needed.
  bool HandleCommand(double t, std::vector<uint8_t>* out);
  // An ASCII command line, without its '\r'.
  void HandleAscii(const std::string& line, double t,
                   std::vector<uint8_t>* out);
  // A setting, from either form: letter (as sent), its arguments. Appends the
  // reply.
  void Set(uint8_t letter, const std::vector<long>& args,
           std::vector<uint8_t>* out);
  // The value of a query and the terminator (the echo is sent already).
  void Query(uint8_t letter, std::vector<uint8_t>* out);
  void StartStreaming(double t, std::vector<uint8_t>* out);
  void Sample(uint8_t lead, double t, std::vector<uint8_t>* out);
  void ResetSettings();
  void UpdateFormat();
  uint8_t StatusByte() const;

  Options options_;
  SensorSource source_;
  RecordObserver observer_;
  RecordFormat format_;
  double period_ = 0.01;
  int w1_ = 1152, w2_ = 1;
  bool filter_ = false;
  bool status_on_ = false;
  bool timestamp_on_ = false;
  uint32_t mask_ = 0;
  std::atomic<bool> plugged_in_{true};
  bool streaming_ = false;
  double next_record_ = 0.0;
  double restart_done_ = -1.0;  // when a restart's reply is due, or -1
  double clock_start_ = 0.0;    // the timestamp's zero
  std::vector<uint8_t> pending_;
  bool caret_ = false;  // a '^' while streaming: "^c" stops
  std::vector<uint8_t> raw_, all_;
  int64_t ignored_bytes_ = 0;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_SIMULATED_UNIT_H_
