#include "dag/glove/unit_server.h"

#include <poll.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "dag/glove/cyberglove.h"
#include "dag/number.h"

namespace dag {
namespace glove {
namespace {

// Whether t lies in the last `duration` seconds of a period of `every`.
bool InFault(double t, double every, double duration) {
  if (every <= 0.0 || duration <= 0.0) return false;
  return std::fmod(t, every) >= every - duration;
}

// When InFault(t, ...) next changes, after t.
double NextChange(double t, double every, double duration) {
  if (every <= 0.0 || duration <= 0.0) {
    return std::numeric_limits<double>::infinity();
  }
  const double base = std::floor(t / every) * every;
  const double on = base + every - duration;
  return t < on ? on : base + every;
}

bool ParsePositive(const std::string& s, double* v) {
  return dag::ParseFiniteNumber(s, v) && *v > 0.0;
}

}  // namespace

void ParsePeriodicFault(const std::string& option, const std::string& text,
                        double* every, double* duration) {
  const size_t colon = text.find(':');
  if (colon == std::string::npos ||
      !ParsePositive(text.substr(0, colon), every) ||
      !ParsePositive(text.substr(colon + 1), duration) || *duration >= *every) {
    throw std::invalid_argument(
        option + " wants EVERY:FOR in seconds with 0 < FOR < EVERY, not '" +
        text + "'");
  }
}

UnitServer::UnitServer(SimulatedUnit* unit, std::string link, Faults faults,
                       double speed)
    : unit_(unit),
      link_(std::move(link)),
      faults_(faults),
      start_(HostSeconds()),
      speed_(speed),
      rng_(faults.seed) {
  if (!(speed > 0.0) || !std::isfinite(speed)) {
    throw std::invalid_argument("the unit's speed must be positive and finite");
  }
  pty_ = std::make_unique<PseudoTerminal>(link_);
}

double UnitServer::Now() const { return (HostSeconds() - start_) * speed_; }

std::string UnitServer::slave_path() const {
  return pty_ ? pty_->slave_path() : std::string();
}

void UnitServer::Output(const std::vector<uint8_t>& bytes) {
  if (!pty_ || bytes.empty()) return;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<uint8_t> out;
  out.reserve(bytes.size() + 8);
  if (faults_.garbage > 0.0 && u(rng_) < faults_.garbage) {
    const int n = std::uniform_int_distribution<int>(1, 6)(rng_);
    for (int i = 0; i < n; ++i) {
      out.push_back(static_cast<uint8_t>(
          std::uniform_int_distribution<int>(0, 255)(rng_)));
    }
    garbage_bytes_ += n;
  }
  for (uint8_t b : bytes) {
    if (faults_.drop_bytes > 0.0 && u(rng_) < faults_.drop_bytes) {
      ++bytes_dropped_;
      continue;
    }
    out.push_back(b);
  }
  pty_->Write(out.data(), out.size());
}

void UnitServer::ApplySchedule(double t) {
  if (faults_.unplug_every > 0.0) {
    unit_->set_plugged_in(
        !InFault(t, faults_.unplug_every, faults_.unplug_for));
  }
  const bool down =
      InFault(t, faults_.disconnect_every, faults_.disconnect_for);
  if (down && pty_) {
    pty_.reset();  // the host's port goes dead; the link dangles
  } else if (!down && !pty_) {
    pty_ = std::make_unique<PseudoTerminal>(link_);
  }
}

bool UnitServer::Serve(double until, int other_fd) {
  std::vector<uint8_t> out;
  uint8_t buffer[512];
  while (!stop_) {
    const double t = Now();
    if (t >= until) return false;
    ApplySchedule(t);
    double next = std::min(
        {until, NextChange(t, faults_.unplug_every, faults_.unplug_for),
         NextChange(t, faults_.disconnect_every, faults_.disconnect_for)});
    if (pty_) {
      out.clear();
      unit_->Advance(t, &out);
      Output(out);
      next = std::min(next, unit_->NextEventTime());
    }
    // The wait in the host's seconds, to the microsecond: at a speed above 1 a
    // record is due every fraction of a millisecond.
    const double wait = std::clamp((next - Now()) / speed_, 0.0, 0.1);
    int mask = 0;
    if (pty_) {
      mask = pty_->Wait(wait, other_fd);
    } else {
      pollfd fd{other_fd, POLLIN, 0};
      const int ms = static_cast<int>(std::ceil(wait * 1000.0));
      if (::poll(&fd, other_fd >= 0 ? 1 : 0, ms) > 0 &&
          (fd.revents & (POLLIN | POLLHUP))) {
        mask = 2;
      }
    }
    if ((mask & 1) && pty_) {
      const size_t n = pty_->Read(buffer, sizeof(buffer));
      out.clear();
      unit_->Receive(buffer, n, Now(), &out);
      Output(out);
    }
    if (mask & 2) return true;
  }
  return false;
}

}  // namespace glove
}  // namespace dag
