// The CyberGlove serial protocol (design/cyberglove.md), in one place for both
// ends: the driver (dag/glove/cyberglove.h) and the simulated interface unit
// (dag/glove/simulated_unit.h).
//
// Commands are an upper-case letter plus raw argument bytes ('T' w1 w2, 'F' 0|1,
// ...) or a query '?' plus a letter. The unit echoes the command's name (the
// letter, or '?' and the letter) and then answers; every reply ends with 0x00.
// Records ('G' once, 'S' streamed) are the lead byte, one byte per sensor
// (1..254), an optional 5-byte timestamp, an optional status byte and 0x00. An
// error is 'e' and a code, before the 0x00.
#ifndef DAG_GLOVE_PROTOCOL_H_
#define DAG_GLOVE_PROTOCOL_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace dag {
namespace glove {

inline constexpr int kDefaultBaud = 115200;
// The rates the driver can set (`--baud`), the default first.
inline const std::vector<int> kBaudRates = {115200, 57600, 38400, 19200, 9600};
// The sample period of 'T w1 w2' is w1 * w2 / kPeriodClock seconds.
inline constexpr double kPeriodClock = 115200.0;

inline constexpr uint8_t kTerminator = 0x00;
inline constexpr uint8_t kCtrlC = 0x03;  // stops streaming
inline constexpr uint8_t kCtrlR = 0x12;  // restarts the interface unit
inline constexpr uint8_t kErrorLead = 'e';
// The restart's 0x00 comes this long after the echo.
inline constexpr double kRestartSeconds = 1.75;

// Error codes, the byte after 'e'.
inline constexpr uint8_t kErrorUnknownCommand = '?';
inline constexpr uint8_t kErrorGloveUnplugged = 'g';
inline constexpr uint8_t kErrorBadNumber = 'n';
inline constexpr uint8_t kErrorSamplingTooFast = 's';

// "glove not plugged in" for 'g', ...; "error 'x'" for a code it does not know.
std::string DescribeError(uint8_t code);

// Status byte ('U 1') bits, and the glove status of '?G'.
inline constexpr uint8_t kStatusPluggedIn = 1 << 0;
inline constexpr uint8_t kStatusWristSwitch = 1 << 1;
inline constexpr uint8_t kStatusLight = 1 << 2;
inline constexpr uint8_t kGloveInitialised = 1 << 0;
inline constexpr uint8_t kGloveConnected = 1 << 1;
inline constexpr uint8_t kGloveReady = kGloveInitialised | kGloveConnected;

inline constexpr int kTimestampBytes = 5;
// Sensor values are bytes 1..254: 0 is the terminator.
inline constexpr int kMinRaw = 1;
inline constexpr int kMaxRaw = 254;

// The record's shape: sensors (18 or 22) and what the unit appends.
struct RecordFormat {
  int sensors = 22;
  bool timestamp = false;  // 'D 1'
  bool status = false;     // 'U 1'

  // Bytes of a data record, lead and terminator included.
  int size() const {
    return 2 + sensors + (timestamp ? kTimestampBytes : 0) + (status ? 1 : 0);
  }
};

// One record as it came from the unit.
struct Record {
  uint8_t lead = 0;          // 'G' or 'S'
  uint8_t error = 0;         // the code of an error record, 0 for data
  std::vector<uint8_t> raw;  // one per sensor (empty for an error record)
  uint64_t timestamp = 0;    // milliseconds of the unit's clock, if sent
  uint8_t status = 0;        // the status byte, if sent
};

// The timestamp is 35 bits of milliseconds in five bytes of seven bits each,
// most significant first, each with bit 7 set so that no byte is 0 (the
// encoding cyberglove.md leaves open; the simulator and the driver share it).
void EncodeTimestamp(uint64_t milliseconds, uint8_t* out);
uint64_t DecodeTimestamp(const uint8_t* bytes);

// The bytes of a data record; raw values outside 1..254 are clamped into it.
std::vector<uint8_t> EncodeRecord(uint8_t lead, const RecordFormat& format,
                                  const std::vector<uint8_t>& raw,
                                  uint64_t timestamp_ms, uint8_t status);
// lead, 'e', code, 0x00.
std::vector<uint8_t> EncodeErrorRecord(uint8_t lead, uint8_t code);

// The sample period words for a rate: w1 * w2 / 115200 s as close to 1 / hz as
// 16-bit words allow. Throws std::invalid_argument for a rate that is not
// positive and finite or too slow for the words (below about 0.03 Hz).
void PeriodWords(double hz, int* w1, int* w2);

// Splits a byte stream into records led by `lead`, syncing on the lead byte and
// the terminator and checking each record's length against the format rather
// than trusting a fixed size: bytes before a lead are skipped, a record of the
// wrong length is dropped (counted), an error record ('e' code) is passed on.
class RecordParser {
 public:
  RecordParser(uint8_t lead, RecordFormat format);

  void set_format(RecordFormat format) { format_ = format; }
  const RecordFormat& format() const { return format_; }

  void Feed(const uint8_t* data, size_t n);
  // The next complete record, in order; false when none is ready.
  bool Next(Record* record);
  // Forgets a partial record (after a stop or a reconnect).
  void Reset();

  int64_t skipped_bytes() const { return skipped_bytes_; }  // outside records
  int64_t bad_records() const { return bad_records_; }      // wrong length
  int64_t records() const { return records_; }              // handed out

 private:
  void Finish();

  uint8_t lead_;
  RecordFormat format_;
  bool in_record_ = false;
  std::vector<uint8_t> current_;  // from the lead, without the terminator
  std::deque<Record> ready_;
  int64_t skipped_bytes_ = 0;
  int64_t bad_records_ = 0;
  int64_t records_ = 0;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_PROTOCOL_H_
