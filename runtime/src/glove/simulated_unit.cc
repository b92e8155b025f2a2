#include "dag/glove/simulated_unit.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace dag {
namespace glove {
namespace {

void Append(std::vector<uint8_t>* out, std::initializer_list<uint8_t> bytes) {
  out->insert(out->end(), bytes.begin(), bytes.end());
}

// An ASCII command line that never ends is dropped after this many bytes.
constexpr size_t kMaxAsciiLine = 64;

// The lower-case letters of the ASCII forms.
bool IsAsciiCommand(uint8_t c) {
  switch (c) {
    case 't':
    case 'f':
    case 'u':
    case 'd':
    case 'm':
    case 'g':
    case 's':
    case 'n':
      return true;
    default:
      return false;
  }
}

// Decimal arguments separated by spaces; false for anything else.
bool ParseDecimals(const std::string& text, std::vector<long>* args) {
  std::istringstream words(text);
  std::string word;
  while (words >> word) {
    if (word.size() > 6) return false;
    for (char ch : word) {
      if (!std::isdigit(static_cast<unsigned char>(ch))) return false;
    }
    args->push_back(std::stol(word));
  }
  return true;
}

}  // namespace

SimulatedUnit::SimulatedUnit(Options options, SensorSource source)
    : options_(options), source_(std::move(source)) {
  if (options_.sensors != 18 && options_.sensors != 22) {
    throw std::invalid_argument("a CyberGlove has 18 or 22 sensors, not " +
                                std::to_string(options_.sensors));
  }
  if (!(options_.rate_hz > 0.0) || !std::isfinite(options_.rate_hz)) {
    throw std::invalid_argument("sample rate must be positive");
  }
  if (options_.baud <= 0) throw std::invalid_argument("baud must be positive");
  if (options_.extra_bytes < 0 || options_.extra_bytes > kMaxExtraBytes) {
    throw std::invalid_argument("extra bytes must be 0.." +
                                std::to_string(kMaxExtraBytes));
  }
  ResetSettings();
}

void SimulatedUnit::ResetSettings() {
  PeriodWords(options_.rate_hz, &w1_, &w2_);
  period_ = w1_ * static_cast<double>(w2_) / kPeriodClock;
  filter_ = false;
  status_on_ = false;
  timestamp_on_ = false;
  mask_ = (1u << options_.sensors) - 1;
  streaming_ = false;
  caret_ = false;
  UpdateFormat();
}

void SimulatedUnit::UpdateFormat() {
  int enabled = 0;
  for (int k = 0; k < options_.sensors; ++k) enabled += (mask_ >> k) & 1;
  format_.sensors = enabled;
  format_.timestamp = timestamp_on_;
  format_.status = status_on_;
  format_.extra = status_on_ ? options_.extra_bytes : 0;
}

std::string SimulatedUnit::InfoText() const {
  return std::string("CyberGlove (simulated by glove-sim), ") +
         std::to_string(options_.sensors) + " sensors, " +
         (options_.right_handed ? "right" : "left") + "-handed";
}

double SimulatedUnit::RecordInterval() const {
  const double line = format_.size() * 10.0 / options_.baud;
  return std::max(period_, line);
}

double SimulatedUnit::NextEventTime() const {
  if (restart_done_ >= 0.0) return restart_done_;
  if (streaming_) return next_record_;
  return std::numeric_limits<double>::infinity();
}

uint8_t SimulatedUnit::StatusByte() const {
  return static_cast<uint8_t>(kStatusAlways | kStatusLight |
                              (plugged_in_ ? kStatusPluggedIn : 0));
}

void SimulatedUnit::Sample(uint8_t lead, double t, std::vector<uint8_t>* out) {
  all_.assign(options_.sensors, 0);
  source_(t, &all_);
  raw_.clear();
  for (int k = 0; k < options_.sensors; ++k) {
    if ((mask_ >> k) & 1) {
      raw_.push_back(
          static_cast<uint8_t>(std::clamp<int>(all_[k], kMinRaw, kMaxRaw)));
    }
  }
  Record r;
  r.lead = lead;
  // The timestamp's 32-bit count wraps, as the unit's does (after 10.4 h).
  r.ticks = static_cast<uint32_t>(
      static_cast<uint64_t>(std::max(0.0, (t - clock_start_) / kTickSeconds)));
  r.status = StatusByte();
  if (!plugged_in_) {
    // No glove to read: the lowest value for every sensor.
    r.error = kErrorGloveUnplugged;
    raw_.assign(raw_.size(), kMinRaw);
  } else if (lead == 'S' && period_ > 0.0 && period_ < RecordInterval()) {
    // Asked for more records than the line carries: it sends what it can,
    // each marked.
    r.error = kErrorSamplingTooFast;
  }
  const std::vector<uint8_t> bytes =
      r.error != 0 ? EncodeErrorRecord(lead, r.error, raw_)
                   : EncodeRecord(lead, format_, raw_, r.ticks, r.status);
  out->insert(out->end(), bytes.begin(), bytes.end());
  if (observer_) {
    r.raw = raw_;
    observer_(t, r);
  }
}

void SimulatedUnit::Advance(double t, std::vector<uint8_t>* out) {
  if (restart_done_ >= 0.0) {
    if (t < restart_done_) return;
    Append(out, {'\r', '\n', kTerminator});
    clock_start_ = restart_done_;
    restart_done_ = -1.0;
  }
  // Records that fell due; a host that stalls the unit gets them late rather
  // than a burst of the missed ones (the unit samples when it can).
  if (streaming_ && t >= next_record_) {
    Sample('S', next_record_, out);
    const double interval = RecordInterval();
    next_record_ += interval;
    if (next_record_ < t) next_record_ = t + interval;
  }
}

void SimulatedUnit::StartStreaming(double t, std::vector<uint8_t>* out) {
  // Every record, the first included, is led by 'S': the lead is the echo.
  streaming_ = true;
  caret_ = false;
  next_record_ = t;
  Advance(t, out);
}

void SimulatedUnit::Receive(const uint8_t* data, size_t n, double t,
                            std::vector<uint8_t>* out) {
  Advance(t, out);
  for (size_t i = 0; i < n; ++i) {
    const uint8_t byte = data[i];
    if (restarting()) {
      ++ignored_bytes_;
      continue;
    }
    if (streaming_) {
      // Only the two stop forms and the restart are heard while streaming.
      if (byte == kCtrlC) {
        streaming_ = false;
        Append(out, {kCtrlC, kTerminator});
      } else if (caret_ && (byte == 'c' || byte == 'C')) {
        streaming_ = false;
        Append(out, {kCaret, byte, kTerminator});
      } else if (byte == kCtrlR) {
        pending_.assign(1, byte);
        HandleCommand(t, out);
      } else {
        ++ignored_bytes_;
      }
      caret_ = streaming_ && byte == kCaret;
      continue;
    }
    pending_.push_back(byte);
    while (!pending_.empty() && HandleCommand(t, out)) {
    }
  }
}

void SimulatedUnit::Set(uint8_t letter, const std::vector<long>& args,
                        std::vector<uint8_t>* out) {
  out->push_back(letter);
  const uint8_t c = static_cast<uint8_t>(std::toupper(letter));
  auto all_within = [&](size_t count, long max) {
    if (args.size() != count) return false;
    for (long a : args) {
      if (a < 0 || a > max) return false;
    }
    return true;
  };
  bool ok = false;
  if (c == 'T' && all_within(2, 65535)) {
    // A zero word: as fast as the unit can (RecordInterval).
    w1_ = static_cast<int>(args[0]);
    w2_ = static_cast<int>(args[1]);
    period_ = w1_ * static_cast<double>(w2_) / kPeriodClock;
    ok = true;
  } else if ((c == 'F' || c == 'U' || c == 'D') && all_within(1, 1)) {
    const bool on = args[0] == 1;
    if (c == 'F') filter_ = on;
    if (c == 'U') status_on_ = on;
    if (c == 'D') timestamp_on_ = on;
    ok = true;
  } else if (c == 'M' && all_within(3, 255)) {
    const uint32_t mask =
        static_cast<uint32_t>(args[0] | (args[1] << 8) | (args[2] << 16)) &
        ((1u << options_.sensors) - 1);
    if (mask != 0) {
      mask_ = mask;
      ok = true;
    }
  }
  if (!ok) Append(out, {kErrorLead, kErrorBadNumber});
  UpdateFormat();
  out->push_back(kTerminator);
}

void SimulatedUnit::Query(uint8_t letter, std::vector<uint8_t>* out) {
  switch (std::toupper(letter)) {
    case 'S':
      out->push_back(static_cast<uint8_t>(options_.sensors));
      break;
    case 'G':
      out->push_back(plugged_in_ ? kGloveReady : kGloveInitialised);
      break;
    case 'R':
      out->push_back(options_.right_handed ? 1 : 0);
      break;
    case 'I': {
      const std::string text = InfoText();
      out->insert(out->end(), text.begin(), text.end());
      break;
    }
    case 'K':  // the sensor mask, sensors 0..7 in the first byte
      Append(out,
             {static_cast<uint8_t>(mask_), static_cast<uint8_t>(mask_ >> 8),
              static_cast<uint8_t>(mask_ >> 16)});
      break;
    case 'P':  // the parameters: bit 0 filter, 1 status byte, 2 timestamp
      out->push_back(static_cast<uint8_t>(kStatusAlways | (filter_ ? 1 : 0) |
                                          (status_on_ ? 2 : 0) |
                                          (timestamp_on_ ? 4 : 0)));
      break;
    case 'N':
      out->push_back(static_cast<uint8_t>(format_.sensors));
      break;
    case 'U':
      out->push_back(status_on_ ? 1 : 0);
      break;
    case 'D':
      out->push_back(timestamp_on_ ? 1 : 0);
      break;
    case 'F':
      out->push_back(filter_ ? 1 : 0);
      break;
    case 'T':
      Append(out, {static_cast<uint8_t>(w1_ >> 8), static_cast<uint8_t>(w1_),
                   static_cast<uint8_t>(w2_ >> 8), static_cast<uint8_t>(w2_)});
      break;
    default:
      Append(out, {kErrorLead, kErrorUnknownCommand});
  }
  out->push_back(kTerminator);
}

void SimulatedUnit::HandleAscii(const std::string& line, double t,
                                std::vector<uint8_t>* out) {
  const uint8_t letter = static_cast<uint8_t>(line[0]);
  std::vector<long> args;
  const bool numbers = ParseDecimals(line.substr(1), &args);
  switch (letter) {
    case 'g':
      Sample('G', t, out);
      return;
    case 's':
      StartStreaming(t, out);
      return;
    case 'n':
      out->push_back(letter);
      Query('N', out);
      return;
    default:
      if (!numbers) args.assign(1, -1);  // "en"
      Set(letter, args, out);
  }
}

bool SimulatedUnit::HandleCommand(double t, std::vector<uint8_t>* out) {
  const uint8_t c = pending_[0];
  size_t used = 1;
  auto need = [&](size_t n) {
    used = n;
    return pending_.size() >= n;
  };
  switch (c) {
    case '\r':
    case '\n':
    case ' ':
      break;  // what ends or separates ASCII commands; nothing to answer
    case 'G':
      Sample('G', t, out);
      break;
    case 'S':
      StartStreaming(t, out);
      break;
    case kCtrlC:
      Append(out, {kCtrlC, kTerminator});
      break;
    case kCaret:
      if (!need(2)) return false;
      if (pending_[1] == 'c' || pending_[1] == 'C') {
        Append(out, {kCaret, pending_[1], kTerminator});
      } else {
        Append(out, {kCaret, kErrorLead, kErrorUnknownCommand, kTerminator});
        used = 1;
      }
      break;
    case kCtrlR:
      Append(out, {kCtrlR});
      ResetSettings();
      restart_done_ = t + kRestartSeconds;
      break;
    case 'T':
      if (!need(5)) return false;
      Set(c,
          {(pending_[1] << 8) | pending_[2], (pending_[3] << 8) | pending_[4]},
          out);
      break;
    case 'F':
    case 'U':
    case 'D':
      if (!need(2)) return false;
      Set(c, {pending_[1]}, out);
      break;
    case 'M':
      if (!need(4)) return false;
      Set(c, {pending_[1], pending_[2], pending_[3]}, out);
      break;
    case 'N':
      out->push_back(c);
      Query('N', out);
      break;
    case '?':
      if (!need(2)) return false;
      Append(out, {'?', pending_[1]});
      Query(pending_[1], out);
      break;
    default:
      if (IsAsciiCommand(c)) {
        size_t end = 1;
        while (end < pending_.size() && pending_[end] != '\r' &&
               pending_[end] != '\n') {
          ++end;
        }
        if (end == pending_.size()) {
          if (pending_.size() <= kMaxAsciiLine) return false;
          Append(out, {c, kErrorLead, kErrorUnknownCommand, kTerminator});
          used = pending_.size();
          break;
        }
        HandleAscii(std::string(pending_.begin(), pending_.begin() + end), t,
                    out);
        used = end + 1;
        break;
      }
      Append(out, {c, kErrorLead, kErrorUnknownCommand, kTerminator});
  }
  pending_.erase(pending_.begin(), pending_.begin() + used);
  return true;
}

}  // namespace glove
}  // namespace dag
