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

void EncodeTimestamp(uint64_t milliseconds, uint8_t* out) {
  for (int i = kTimestampBytes - 1; i >= 0; --i) {
    out[i] = static_cast<uint8_t>(0x80 | (milliseconds & 0x7f));
    milliseconds >>= 7;
  }
}

uint64_t DecodeTimestamp(const uint8_t* bytes) {
  uint64_t ms = 0;
  for (int i = 0; i < kTimestampBytes; ++i) ms = (ms << 7) | (bytes[i] & 0x7f);
  return ms;
}

std::vector<uint8_t> EncodeRecord(uint8_t lead, const RecordFormat& format,
                                  const std::vector<uint8_t>& raw,
                                  uint64_t timestamp_ms, uint8_t status) {
  if (static_cast<int>(raw.size()) != format.sensors) {
    throw std::invalid_argument("EncodeRecord: " + std::to_string(raw.size()) +
                                " values for " +
                                std::to_string(format.sensors) + " sensors");
  }
  std::vector<uint8_t> out;
  out.reserve(format.size());
  out.push_back(lead);
  for (uint8_t v : raw) {
    out.push_back(static_cast<uint8_t>(std::clamp<int>(v, kMinRaw, kMaxRaw)));
  }
  if (format.timestamp) {
    uint8_t ts[kTimestampBytes];
    EncodeTimestamp(timestamp_ms, ts);
    out.insert(out.end(), ts, ts + kTimestampBytes);
  }
  if (format.status) out.push_back(status == 0 ? kStatusPluggedIn : status);
  out.push_back(kTerminator);
  return out;
}

std::vector<uint8_t> EncodeErrorRecord(uint8_t lead, uint8_t code) {
  return {lead, kErrorLead, code, kTerminator};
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
  const size_t want = static_cast<size_t>(format_.size()) - 1;  // no terminator
  if (current_.size() == 3 && current_[1] == kErrorLead) {
    Record r;
    r.lead = current_[0];
    r.error = current_[2];
    ready_.push_back(std::move(r));
    ++records_;
    current_.clear();
    return;
  }
  size_t start = 0;
  if (current_.size() != want) {
    // A lost terminator merges a record into the one before: keep the tail
    // when it is a whole record of its own.
    if (current_.size() > want && current_[current_.size() - want] == lead_) {
      start = current_.size() - want;
      skipped_bytes_ += static_cast<int64_t>(start);
    } else {
      ++bad_records_;
      skipped_bytes_ += static_cast<int64_t>(current_.size()) + 1;
      current_.clear();
      return;
    }
  }
  const uint8_t* p = current_.data() + start;
  Record r;
  r.lead = p[0];
  r.raw.assign(p + 1, p + 1 + format_.sensors);
  size_t at = 1 + format_.sensors;
  if (format_.timestamp) {
    r.timestamp = DecodeTimestamp(p + at);
    at += kTimestampBytes;
  }
  if (format_.status) r.status = p[at];
  ready_.push_back(std::move(r));
  ++records_;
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
