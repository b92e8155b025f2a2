// The CyberGlove driver over libserial: open the port, query the unit, poll
// ('G') or stream ('S', stopped by Ctrl-C) records, set the sample rate and
// the record's extras. Every failure is a dag::glove::GloveError that says
// what happened (timeout, glove unplugged, an error reply, a garbled reply, the
// port lost); GloveStream (dag/glove/stream.h) builds a session that survives
// them on top of this class.
#ifndef DAG_GLOVE_CYBERGLOVE_H_
#define DAG_GLOVE_CYBERGLOVE_H_

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "dag/glove/protocol.h"

namespace LibSerial {
class SerialPort;
}

namespace dag {
namespace glove {

class GloveError : public std::runtime_error {
 public:
  enum class Kind {
    kPort,        // the port cannot be opened, or was lost (unplugged cable)
    kTimeout,     // no (complete) reply within the read timeout
    kUnplugged,   // the glove is not plugged into the interface unit ('eg')
    kErrorReply,  // another error reply ('e?', 'en', 'es')
    kProtocol,    // a reply that does not follow the protocol
  };
  GloveError(Kind kind, const std::string& message)
      : std::runtime_error(message), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

// One sample: the sensor bytes and what came with them.
struct Sample {
  std::vector<uint8_t> raw;  // one per sensor, 1..254
  uint64_t timestamp = 0;    // the unit's milliseconds, when 'D 1'
  uint8_t status = 0;        // the status byte, when 'U 1'
  double host_time = 0.0;    // seconds of the host's steady clock at arrival
};

// Seconds of a steady clock (the same for every Sample::host_time).
double HostSeconds();

class CyberGlove {
 public:
  struct Options {
    int baud = kDefaultBaud;  // 115200, 57600, 38400, 19200 or 9600
    int timeout_ms = 1000;    // for each reply
  };

  CyberGlove();
  ~CyberGlove();
  CyberGlove(const CyberGlove&) = delete;
  CyberGlove& operator=(const CyberGlove&) = delete;

  // Opens the port (exclusively) at 8N1 without flow control, drops what is
  // waiting, stops a stream the unit may still be sending and asks the number
  // of sensors. Throws GloveError (kPort when the port cannot be opened,
  // std::invalid_argument for an unsupported baud).
  void Open(const std::string& path, const Options& options);
  void Open(const std::string& path) { Open(path, Options()); }
  void Close();
  bool is_open() const;
  const std::string& path() const { return path_; }
  const Options& options() const { return options_; }

  // What '?S' said at Open.
  int sensors() const { return format_.sensors; }
  const RecordFormat& format() const { return format_; }

  int QuerySensors();      // '?S': 18 or 22
  int QueryGloveStatus();  // '?G': kGloveInitialised | kGloveConnected
  bool QueryRightHanded(); // '?R'
  std::string QueryInfo(); // '?i'

  // 'T w1 w2': the period w1 * w2 / 115200 s closest to 1 / hz.
  void SetSampleRate(double hz);
  void SetSamplePeriod(int w1, int w2);
  void SetFilter(bool on);     // 'F'
  void SetStatusByte(bool on); // 'U': records carry the status byte
  void SetTimestamp(bool on);  // 'D': records carry a 5-byte timestamp
  // Ctrl-R: restarts the unit (its settings go back to the defaults) and
  // waits for the 0x00 that ends the restart.
  void Restart();

  // 'G': one sample.
  Sample Poll();

  // 'S': the unit streams records until StopStreaming.
  void StartStreaming();
  enum class Read { kSample, kError, kTimeout };
  // The next streamed record within timeout_ms: a sample, an error record
  // (*error gets its code, e.g. kErrorGloveUnplugged) or nothing in time.
  // Garbled records are skipped (parser() counts them). Throws GloveError
  // kPort when the port is lost.
  Read ReadStreamed(Sample* sample, uint8_t* error, int timeout_ms);
  // Ctrl-C, then drops the records still on the way.
  void StopStreaming();
  bool streaming() const { return streaming_; }

  const RecordParser& parser() const { return parser_; }

 private:
  void Send(std::initializer_list<uint8_t> bytes);
  void SendBytes(const std::vector<uint8_t>& bytes);
  // Reads one byte within the deadline (HostSeconds); false on timeout.
  bool ReadByte(uint8_t* byte, double deadline);
  // Reads a reply that starts with `echo`; returns what follows the echo up to
  // (without) the terminator. value_bytes >= 0: exactly that many bytes follow
  // (values may be 0); -1: up to the first 0x00. Throws GloveError on an error
  // reply, a timeout or a garbled reply.
  std::vector<uint8_t> ReadReply(const std::string& command,
                                 const std::vector<uint8_t>& echo,
                                 int value_bytes);
  void SetFlag(uint8_t command, bool on);
  // Drops input until the line is quiet for quiet_ms.
  void Drain(int quiet_ms);
  [[noreturn]] void PortLost(const std::string& what);

  std::unique_ptr<LibSerial::SerialPort> port_;
  std::string path_;
  Options options_;
  RecordFormat format_;
  RecordParser parser_;
  bool streaming_ = false;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_CYBERGLOVE_H_
