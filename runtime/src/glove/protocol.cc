#include "dag/glove/protocol.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dag {
namespace glove {
namespace {

// A record that has not ended after this many bytes is garbage: drop it rather
// than grow without bound while the terminator is lost.
constexpr size_t kMaxRecordBytes = 4096;

}  // namespace

std::string DescribeError(uint8_t code) {
  switch (code) {
    case kErrorUnknownCommand:
      return "unknown command (reply 'e?')";
    case kErrorGloveUnplugged:
      return "glove not plugged in (reply 'eg')";
    case kErrorBadNumber:
      return "bad number (reply 'en')";
    case kErrorSamplingTooFast:
      return "sampling too fast (reply 'es')";
    default:
      return "error code " + std::to_string(code);
  }
}

bool IsErrorCode(uint8_t code) {
  return code == kErrorUnknownCommand || code == kErrorGloveUnplugged ||
         code == kErrorBadNumber || code == kErrorSamplingTooFast;
}

void EncodeTimestamp(uint32_t ticks, uint8_t* out) {
  uint8_t flags = 0x80;
  for (int i = 0; i < 4; ++i) {
    const uint8_t b = static_cast<uint8_t>(ticks >> (8 * i));
    if (b == 0) flags |= static_cast<uint8_t>(1 << i);
    out[1 + i] = b == 0 ? 1 : b;
  }
  out[0] = flags;
}

uint32_t DecodeTimestamp(const uint8_t* bytes) {
  uint32_t ticks = 0;
  for (int i = 0; i < 4; ++i) {
    const uint32_t b = (bytes[0] & (1 << i)) ? 0 : bytes[1 + i];
    ticks |= b << (8 * i);
  }
  return ticks;
}

namespace {

void AppendSensors(const std::vector<uint8_t>& raw, std::vector<uint8_t>* out) {
  for (uint8_t v : raw) {
    out->push_back(static_cast<uint8_t>(std::clamp<int>(v, kMinRaw, kMaxRaw)));
  }
}

}  // namespace

std::vector<uint8_t> EncodeRecord(uint8_t lead, const RecordFormat& format,
                                  const std::vector<uint8_t>& raw,
                                  uint32_t ticks, uint8_t status) {
  if (static_cast<int>(raw.size()) != format.sensors) {
    throw std::invalid_argument("EncodeRecord: " + std::to_string(raw.size()) +
                                " values for " +
                                std::to_string(format.sensors) + " sensors");
  }
  std::vector<uint8_t> out;
  out.reserve(format.size());
  out.push_back(lead);
  AppendSensors(raw, &out);
  if (format.timestamp) {
    uint8_t ts[kTimestampBytes];
    EncodeTimestamp(ticks, ts);
    out.insert(out.end(), ts, ts + kTimestampBytes);
  }
  if (format.status) out.push_back(static_cast<uint8_t>(status | kStatusAlways));
  out.insert(out.end(), static_cast<size_t>(format.extra), 0x81);
  out.push_back(kTerminator);
  return out;
}

std::vector<uint8_t> EncodeErrorRecord(uint8_t lead, uint8_t code,
                                       const std::vector<uint8_t>& raw) {
  std::vector<uint8_t> out{lead};
  AppendSensors(raw, &out);
  out.insert(out.end(), {kErrorLead, code, kTerminator});
  return out;
}

RecordKind DecodeRecord(const uint8_t* p, size_t n, const RecordFormat& format,
                        Record* record) {
  const size_t sensors = static_cast<size_t>(format.sensors);
  // An error follows the sensor bytes (or, from some units, the lead alone).
  // Where the format has a timestamp or a status byte there, that byte has bit
  // 7 set and is never 'e'.
  const size_t at = n == 3 ? 1 : 1 + sensors;
  if ((n == 3 || n == sensors + 3) && p[at] == kErrorLead &&
      IsErrorCode(p[at + 1])) {
    record->lead = p[0];
    record->error = p[at + 1];
    record->raw.assign(p + 1, p + at);
    record->ticks = 0;
    record->status = 0;
    return RecordKind::kError;
  }
  if (n + 1 != static_cast<size_t>(format.size())) return RecordKind::kWrongLength;
  record->lead = p[0];
  record->error = 0;
  record->raw.assign(p + 1, p + 1 + sensors);
  size_t i = 1 + sensors;
  record->ticks = 0;
  if (format.timestamp) {
    record->ticks = DecodeTimestamp(p + i);
    i += kTimestampBytes;
  }
  record->status = format.status ? p[i] : 0;
  return RecordKind::kData;
}

void PeriodWords(double hz, int* w1, int* w2) {
  if (!(hz > 0.0) || !std::isfinite(hz)) {
    throw std::invalid_argument("sample rate must be positive and finite");
  }
  const double ticks = kPeriodClock / hz;
  const double max_word = 65535.0;
  if (ticks > max_word * max_word) {
    throw std::invalid_argument("sample rate too slow for the period words");
  }
  int b = 1;
  if (ticks > max_word) b = static_cast<int>(std::ceil(ticks / max_word));
  const int a = std::max(1, static_cast<int>(std::lround(ticks / b)));
  *w1 = std::min(a, 65535);
  *w2 = b;
}

RecordParser::RecordParser(uint8_t lead, RecordFormat format)
    : lead_(lead), format_(format) {}

void RecordParser::Reset() {
  in_record_ = false;
  current_.clear();
  ready_.clear();
}

void RecordParser::Feed(const uint8_t* data, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    const uint8_t byte = data[i];
    if (!in_record_) {
      if (byte == lead_) {
        in_record_ = true;
        current_.assign(1, byte);
      } else {
        ++skipped_bytes_;
      }
      continue;
    }
    if (byte == kTerminator) {
      Finish();
      continue;
    }
    current_.push_back(byte);
    if (current_.size() > kMaxRecordBytes) {
      ++bad_records_;
      skipped_bytes_ += static_cast<int64_t>(current_.size());
      Reset();
    }
  }
}

void RecordParser::Finish() {
  in_record_ = false;
  Record r;
  const size_t n = current_.size();
  RecordKind kind = DecodeRecord(current_.data(), n, format_, &r);
  if (kind == RecordKind::kWrongLength) {
    // A unit that adds bytes after the status byte (or stopped adding them):
    // follow it once its records keep that length.
    const size_t base = static_cast<size_t>(format_.base_size()) - 1;
    if (n >= base && n <= base + kMaxExtraBytes) {
      if (n == candidate_length_) {
        ++candidate_count_;
      } else {
        candidate_length_ = n;
        candidate_count_ = 1;
      }
      if (candidate_count_ >= kAdoptLength) {
        format_.extra = static_cast<int>(n - base);
        kind = DecodeRecord(current_.data(), n, format_, &r);
      }
    } else {
      // A lost terminator merges a record into the one before: keep the tail
      // when it is a whole record of its own.
      const size_t want = static_cast<size_t>(format_.size()) - 1;
      if (n > want && current_[n - want] == lead_ &&
          DecodeRecord(current_.data() + (n - want), want, format_, &r) ==
              RecordKind::kData) {
        skipped_bytes_ += static_cast<int64_t>(n - want);
        kind = RecordKind::kData;
      }
    }
  }
  if (kind != RecordKind::kWrongLength) candidate_count_ = 0;
  if (kind == RecordKind::kWrongLength) {
    ++bad_records_;
    skipped_bytes_ += static_cast<int64_t>(n) + 1;
  } else {
    ready_.push_back(std::move(r));
    ++records_;
  }
  current_.clear();
}

bool RecordParser::Next(Record* record) {
  if (ready_.empty()) return false;
  *record = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

}  // namespace glove
}  // namespace dag
