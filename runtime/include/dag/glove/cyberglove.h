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
  uint32_t ticks = 0;        // the unit's timestamp when 'D 1', 8.68048 us ticks
  double timestamp = 0.0;    // ... in seconds (ticks * kTickSeconds)
  uint8_t status = 0;        // the status byte, when 'U 1' (bit 7 set)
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
  int sensors() const { return parser_.format().sensors; }
  // The records' shape, with the bytes the unit adds once they were seen.
  const RecordFormat& format() const { return parser_.format(); }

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
  // waits for the reply that ends the restart ("\r\n" and 0x00, or 0x00).
  void Restart();

  // 'G': one sample. An error in the record is thrown (kUnplugged for 'eg',
  // kErrorReply otherwise).
  Sample Poll();

  // 'S': the unit streams records until StopStreaming.
  void StartStreaming();
  enum class Read { kSample, kError, kTimeout };
  // The next streamed record within timeout_ms: a sample, a record with an
  // error (*error gets its code, e.g. kErrorGloveUnplugged, and *sample the
  // record's sensor bytes) or nothing in time. Garbled records are skipped
  // (parser() counts them). Throws GloveError kPort when the port is lost.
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
  // (values may be 0); -1: up to the first 0x00, as it came. Either framing
  // a unit uses is accepted for value_bytes >= 0: the value alone, or (for a
  // setting) after the echo of its argument bytes `args`, and either of them
  // followed by "\r\n". Throws GloveError on
  // an error reply, a timeout or a garbled reply.
  std::vector<uint8_t> ReadReply(const std::string& command,
                                 const std::vector<uint8_t>& echo,
                                 int value_bytes,
                                 const std::vector<uint8_t>& args = {});
  // Fills a sample from a record; throws GloveError for an error in it.
  static Sample ToSample(const Record& record);
  void SetFlag(uint8_t command, bool on);
  // Drops input until the line is quiet for quiet_ms.
  void Drain(int quiet_ms);
  [[noreturn]] void PortLost(const std::string& what);

  std::unique_ptr<LibSerial::SerialPort> port_;
  std::string path_;
  Options options_;
  RecordParser parser_;
  bool streaming_ = false;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_CYBERGLOVE_H_
