#include "dag/glove/simulated_unit.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace dag {
namespace glove {
namespace {

void Append(std::vector<uint8_t>* out, std::initializer_list<uint8_t> bytes) {
  out->insert(out->end(), bytes.begin(), bytes.end());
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
  ResetSettings();
}

void SimulatedUnit::ResetSettings() {
  format_ = RecordFormat{options_.sensors, false, false};
  int w1 = 0, w2 = 0;
  PeriodWords(options_.rate_hz, &w1, &w2);
  period_ = w1 * static_cast<double>(w2) / kPeriodClock;
  filter_ = false;
  streaming_ = false;
}

std::string SimulatedUnit::InfoText() const {
  return std::string("CyberGlove (simulated by glove-sim), ") +
         std::to_string(options_.sensors) + " sensors, " +
         (options_.right_handed ? "right" : "left") + "-handed";
}

double SimulatedUnit::NextEventTime() const {
  if (restart_done_ >= 0.0) return restart_done_;
  if (streaming_) return next_record_;
  return std::numeric_limits<double>::infinity();
}

void SimulatedUnit::Sample(uint8_t lead, double t, std::vector<uint8_t>* out) {
  if (!plugged_in_) {
    const std::vector<uint8_t> e = EncodeErrorRecord(lead, kErrorGloveUnplugged);
    out->insert(out->end(), e.begin(), e.end());
    return;
  }
  raw_.assign(options_.sensors, 0);
  source_(t, &raw_);
  const uint64_t ms =
      static_cast<uint64_t>(std::max(0.0, (t - clock_start_) * 1000.0));
  const std::vector<uint8_t> r =
      EncodeRecord(lead, format_, raw_, ms, kStatusPluggedIn);
  out->insert(out->end(), r.begin(), r.end());
}

void SimulatedUnit::Advance(double t, std::vector<uint8_t>* out) {
  if (restart_done_ >= 0.0) {
    if (t < restart_done_) return;
    out->push_back(kTerminator);
    clock_start_ = restart_done_;
    restart_done_ = -1.0;
  }
  // Records that fell due; a host that stalls the unit gets them late rather
  // than a burst of the missed ones (the unit samples when it can).
  if (streaming_ && t >= next_record_) {
    Sample('S', next_record_, out);
    next_record_ += period_;
    if (next_record_ < t) next_record_ = t + period_;
  }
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
      if (byte == kCtrlC) {
        streaming_ = false;
        Append(out, {kCtrlC, kTerminator});
      } else if (byte == kCtrlR) {
        pending_.assign(1, byte);
        HandleCommand(t, out);
      } else {
        ++ignored_bytes_;
      }
      continue;
    }
    pending_.push_back(byte);
    while (!pending_.empty() && HandleCommand(t, out)) {
    }
  }
}

bool SimulatedUnit::HandleCommand(double t, std::vector<uint8_t>* out) {
  const uint8_t c = pending_[0];
  size_t used = 1;
  switch (c) {
    case 'G':
      Sample('G', t, out);
      break;
    case 'S':
      // Every record, the first included, is led by 'S': the lead is the echo.
      streaming_ = true;
      next_record_ = t;
      Advance(t, out);
      break;
    case kCtrlC:
      Append(out, {kCtrlC, kTerminator});
      break;
    case kCtrlR:
      Append(out, {kCtrlR});
      ResetSettings();
      restart_done_ = t + kRestartSeconds;
      break;
    case 'T': {
      if (pending_.size() < 5) return false;
      used = 5;
      const int w1 = (pending_[1] << 8) | pending_[2];
      const int w2 = (pending_[3] << 8) | pending_[4];
      out->push_back('T');
      const double period = w1 * static_cast<double>(w2) / kPeriodClock;
      const double record_time = format_.size() * 10.0 / options_.baud;
      if (w1 == 0 || w2 == 0) {
        Append(out, {kErrorLead, kErrorBadNumber});
      } else if (period < record_time) {
        Append(out, {kErrorLead, kErrorSamplingTooFast});
      } else {
        period_ = period;
      }
      out->push_back(kTerminator);
      break;
    }
    case 'F':
    case 'U':
    case 'D': {
      if (pending_.size() < 2) return false;
      used = 2;
      const uint8_t v = pending_[1];
      out->push_back(c);
      if (v > 1) {
        Append(out, {kErrorLead, kErrorBadNumber});
      } else if (c == 'F') {
        filter_ = v == 1;
      } else if (c == 'U') {
        format_.status = v == 1;
      } else {
        format_.timestamp = v == 1;
      }
      out->push_back(kTerminator);
      break;
    }
    case '?': {
      if (pending_.size() < 2) return false;
      used = 2;
      const uint8_t q = pending_[1];
      Append(out, {'?', q});
      switch (q) {
        case 'S':
          out->push_back(static_cast<uint8_t>(options_.sensors));
          break;
        case 'G':
          out->push_back(plugged_in_ ? kGloveReady : kGloveInitialised);
          break;
        case 'R':
          out->push_back(options_.right_handed ? 1 : 0);
          break;
        case 'i': {
          const std::string text = InfoText();
          out->insert(out->end(), text.begin(), text.end());
          break;
        }
        default:
          Append(out, {kErrorLead, kErrorUnknownCommand});
      }
      out->push_back(kTerminator);
      break;
    }
    default:
      Append(out, {c, kErrorLead, kErrorUnknownCommand, kTerminator});
  }
  pending_.erase(pending_.begin(), pending_.begin() + used);
  return true;
}

}  // namespace glove
}  // namespace dag
