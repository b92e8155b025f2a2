// The CyberGlove serial protocol (design/cyberglove.md), in one place for both
// ends: the driver (dag/glove/cyberglove.h) and the simulated interface unit
// (dag/glove/simulated_unit.h).
//
// Commands are an upper-case letter plus raw argument bytes ('T' w1 w2, 'F' 0|1,
// ...), the same letter in lower case with decimal arguments ended by '\r'
// ("t 1152 1\r"), or a query '?' plus a letter. The unit echoes the command's
// name (the letter, or '?' and the letter) and then answers; every reply ends
// with 0x00. Records ('G' once, 'S' streamed) are the lead byte, one byte per
// sensor (1..254), an optional 5-byte timestamp, an optional status byte, the
// bytes some units add after it, and 0x00. An error in a record is 'e' and a
// code right after the sensor bytes, before the 0x00.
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
inline constexpr uint8_t kCaret = '^';   // "^c", the caret form of Ctrl-C
inline constexpr uint8_t kCtrlR = 0x12;  // restarts the interface unit
inline constexpr uint8_t kErrorLead = 'e';
// The restart's "\r\n" and 0x00 come this long after the echo.
inline constexpr double kRestartSeconds = 1.75;

// Error codes, the byte after 'e'.
inline constexpr uint8_t kErrorUnknownCommand = '?';
inline constexpr uint8_t kErrorGloveUnplugged = 'g';
inline constexpr uint8_t kErrorBadNumber = 'n';
inline constexpr uint8_t kErrorSamplingTooFast = 's';

// "glove not plugged in" for 'g', ...; "error 'x'" for a code it does not know.
std::string DescribeError(uint8_t code);

// True for the codes of DescribeError (and so of an error inside a record).
bool IsErrorCode(uint8_t code);

// Status byte ('U 1') bits (bit 7 is always set, manual p. 41), and the glove
// status of '?G'.
inline constexpr uint8_t kStatusPluggedIn = 1 << 0;
inline constexpr uint8_t kStatusWristSwitch = 1 << 1;
inline constexpr uint8_t kStatusLight = 1 << 2;
inline constexpr uint8_t kStatusAlways = 1 << 7;
inline constexpr uint8_t kGloveInitialised = 1 << 0;
inline constexpr uint8_t kGloveConnected = 1 << 1;
inline constexpr uint8_t kGloveReady = kGloveInitialised | kGloveConnected;

inline constexpr int kTimestampBytes = 5;
// The timestamp counts ticks of this many seconds (manual p. 28).
inline constexpr double kTickSeconds = 8.68048e-6;
// Bytes some units add after the status byte: the parser accepts records up to
// this many bytes longer than the format says once they keep coming.
inline constexpr int kMaxExtraBytes = 4;
// Sensor values are bytes 1..254: 0 is the terminator.
inline constexpr int kMinRaw = 1;
inline constexpr int kMaxRaw = 254;

// The record's shape: sensors (18 or 22) and what the unit appends.
struct RecordFormat {
  int sensors = 22;
  bool timestamp = false;  // 'D 1'
  bool status = false;     // 'U 1'
  int extra = 0;           // bytes after the status byte (some units)

  // Bytes of a data record without what a unit adds, lead and terminator
  // included.
  int base_size() const {
    return 2 + sensors + (timestamp ? kTimestampBytes : 0) + (status ? 1 : 0);
  }
  // Bytes of a data record, lead and terminator included.
  int size() const { return base_size() + extra; }
};

// One record as it came from the unit.
struct Record {
  uint8_t lead = 0;          // 'G' or 'S'
  uint8_t error = 0;         // the code of an error in the record, 0 if none
  std::vector<uint8_t> raw;  // one per sensor (empty for a bare "S e g")
  uint32_t ticks = 0;        // the timestamp, ticks of kTickSeconds, if sent
  uint8_t status = 0;        // the status byte, if sent
};

// The timestamp (manual p. 28): a flags byte, then a 32-bit count of ticks,
// least significant byte first. Bit i of the flags says byte i of the count
// was 0 and is sent as 1 (0 is the terminator). Bit 7 of the flags byte is
// always set so that it is never 0 itself (cyberglove.md leaves this open;
// a decoder reads only bits 0..3).
void EncodeTimestamp(uint32_t ticks, uint8_t* out);
uint32_t DecodeTimestamp(const uint8_t* bytes);

// The bytes of a data record; raw values outside 1..254 are clamped into it.
// format.extra bytes (0x80 | 1, never 0) follow the status byte.
std::vector<uint8_t> EncodeRecord(uint8_t lead, const RecordFormat& format,
                                  const std::vector<uint8_t>& raw,
                                  uint32_t ticks, uint8_t status);
// A record with an error: lead, the sensor bytes (clamped; none when `raw` is
// empty), 'e', code, 0x00.
std::vector<uint8_t> EncodeErrorRecord(uint8_t lead, uint8_t code,
                                       const std::vector<uint8_t>& raw = {});

// What the bytes of one record (lead up to, without, the terminator) hold.
enum class RecordKind { kData, kError, kWrongLength };
// Decodes them against the format: a data record of format.size() - 1 bytes,
// or an error record (the sensor bytes, then 'e' and a code; or only 'e' and a
// code after the lead). *record is filled for kData and kError.
RecordKind DecodeRecord(const uint8_t* bytes, size_t n,
                        const RecordFormat& format, Record* record);

// The sample period words for a rate: w1 * w2 / 115200 s as close to 1 / hz as
// 16-bit words allow. Throws std::invalid_argument for a rate that is not
// positive and finite or too slow for the words (below about 0.03 Hz).
void PeriodWords(double hz, int* w1, int* w2);

// Splits a byte stream into records led by `lead`, syncing on the lead byte and
// the terminator and checking each record's length against the format rather
// than trusting a fixed size: bytes before a lead are skipped, a record of the
// wrong length is dropped (counted), a record with an error is passed on.
// A unit that sends up to kMaxExtraBytes more (or, after such a unit, fewer)
// bytes per record than the format says is followed once kAdoptLength records
// in a row have the same such length: format().extra then holds the count.
class RecordParser {
 public:
  static constexpr int kAdoptLength = 5;

  RecordParser(uint8_t lead, RecordFormat format);

  // The unit's settings changed; the bytes it adds (format().extra) stay.
  void set_format(RecordFormat format) {
    format.extra = format_.extra;
    format_ = format;
  }
  const RecordFormat& format() const { return format_; }
  // What the unit adds, learnt elsewhere (a polled record).
  void set_extra(int extra) { format_.extra = extra; }

  void Feed(const uint8_t* data, size_t n);
  // The next complete record, in order; false when none is ready.
  bool Next(Record* record);
  // Forgets the records not yet handed out and a partial one (after a stop or
  // a reconnect: what came before belongs to the stream that ended).
  void Reset();

  int64_t skipped_bytes() const { return skipped_bytes_; }  // outside records
  int64_t bad_records() const { return bad_records_; }      // wrong length
  int64_t records() const { return records_; }              // handed out

 private:
  void Finish();

  uint8_t lead_;
  RecordFormat format_;
  bool in_record_ = false;
  size_t candidate_length_ = 0;  // a record length other than the format's
  int candidate_count_ = 0;      // ... seen this many times in a row
  std::vector<uint8_t> current_;  // from the lead, without the terminator
  std::deque<Record> ready_;
  int64_t skipped_bytes_ = 0;
  int64_t bad_records_ = 0;
  int64_t records_ = 0;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_PROTOCOL_H_
