#include "dag/glove/stream.h"

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace dag {
namespace glove {

RecordLog::RecordLog(const std::string& path) : start_(HostSeconds()) {
  if (path.empty()) return;
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    throw std::runtime_error("cannot write " + path + ": " +
                             std::strerror(errno));
  }
}

RecordLog::~RecordLog() {
  if (file_ != nullptr) std::fclose(file_);
}

double RecordLog::Seconds() const { return HostSeconds() - start_; }

void RecordLog::set_label(std::string label) {
  std::lock_guard<std::mutex> lock(mutex_);
  label_ = std::move(label);
}

void RecordLog::WriteSample(const Sample& sample) {
  if (file_ == nullptr) return;
  std::lock_guard<std::mutex> lock(mutex_);
  std::fprintf(file_, "%.4f %s", sample.host_time - start_, label_.c_str());
  for (uint8_t v : sample.raw) std::fprintf(file_, " %d", v);
  std::fputc('\n', file_);
  std::fflush(file_);
}

void RecordLog::WriteEvent(const std::string& event) {
  if (file_ == nullptr) return;
  std::lock_guard<std::mutex> lock(mutex_);
  std::fprintf(file_, "# %.4f %s\n", Seconds(), event.c_str());
  std::fflush(file_);
}

GloveStream::GloveStream(std::string path, Options options, Report report,
                         RecordLog* log)
    : path_(std::move(path)),
      options_(options),
      report_(std::move(report)),
      log_(log) {}

GloveStream::~GloveStream() { Stop(); }

void GloveStream::Event(const std::string& what) {
  if (report_) report_(what);
  if (log_ != nullptr) log_->WriteEvent(what);
}

int64_t GloveStream::bad_records() const {
  return bad_records_before_ + glove_.parser().bad_records();
}

bool GloveStream::OpenAndStream(double deadline, std::string* last) {
  while (true) {
    int changed = 0;
    try {
      glove_.Open(path_, options_.glove);
      if (sensors_ == 0 || glove_.sensors() == sensors_) {
        sensors_ = glove_.sensors();
        // A unit left with its timestamp or status byte on by another program
        // would send records of another shape.
        glove_.SetTimestamp(false);
        glove_.SetStatusByte(false);
        glove_.SetSampleRate(options_.rate_hz);
        glove_.StartStreaming();
        return true;
      }
      changed = glove_.sensors();
    } catch (const GloveError& e) {
      *last = e.what();
    }
    bad_records_before_ += glove_.parser().bad_records();
    glove_.Close();
    if (changed != 0) {
      // Another glove behind the same port: this session's samples would mix.
      throw GloveError(GloveError::Kind::kProtocol,
                       "the unit on " + path_ + " now reports " +
                           std::to_string(changed) + " sensors, not " +
                           std::to_string(sensors_));
    }
    if (HostSeconds() >= deadline || cancelled_) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

void GloveStream::Start() {
  std::string last;
  if (!OpenAndStream(HostSeconds() + options_.reconnect_seconds, &last)) {
    throw GloveError(GloveError::Kind::kPort, last);
  }
  if (log_ != nullptr) {
    log_->WriteEvent("glove on " + path_ + ": " + std::to_string(sensors_) +
                     " sensors at " + std::to_string(options_.rate_hz) + " Hz");
  }
}

void GloveStream::Reconnect(const std::string& why) {
  Event(why + "; reconnecting to " + path_);
  bad_records_before_ += glove_.parser().bad_records();
  glove_.Close();
  std::string last = why;
  if (!OpenAndStream(HostSeconds() + options_.reconnect_seconds, &last)) {
    throw GloveError(GloveError::Kind::kPort,
                     "gave up reconnecting to " + path_ + " after " +
                         std::to_string(options_.reconnect_seconds) +
                         " s: " + last);
  }
  ++reconnects_;
  quiet_in_a_row_ = 0;
  Event("reconnected to " + path_);
}

bool GloveStream::Next(Sample* out) {
  while (!cancelled_) {
    if (!glove_.is_open()) Reconnect("serial port closed");
    std::string lost;  // why the connection has to be made anew
    try {
      Sample sample;
      uint8_t error = 0;
      switch (glove_.ReadStreamed(&sample, &error, options_.quiet_ms)) {
        case CyberGlove::Read::kSample:
          quiet_in_a_row_ = 0;
          if (unplugged_) {
            unplugged_ = false;
            Event("glove plugged in again");
          }
          ++samples_;
          if (log_ != nullptr) log_->WriteSample(sample);
          *out = std::move(sample);
          return true;
        case CyberGlove::Read::kError:
          quiet_in_a_row_ = 0;
          if (error == kErrorGloveUnplugged) {
            ++unplugged_records_;
            if (!unplugged_) {
              unplugged_ = true;
              Event("glove not plugged in (the unit's records end in 'eg'); "
                    "waiting for it");
            }
            break;
          }
          if (error == kErrorSamplingTooFast && !sample.raw.empty()) {
            // A complete record, marked: the unit samples as fast as the line
            // carries records, slower than asked. The sensor bytes are good.
            if (too_fast_records_++ == 0) {
              Event("sampling too fast (the unit's records end in 'es'): the "
                    "rate is more than the line carries; reading on");
            }
            quiet_in_a_row_ = 0;
            unplugged_ = false;
            ++samples_;
            if (log_ != nullptr) log_->WriteSample(sample);
            *out = std::move(sample);
            return true;
          }
          Event("the unit sent an error record: " + DescribeError(error));
          break;
        case CyberGlove::Read::kTimeout:
          // A line that stays quiet through a restart of the stream is dead
          // in a way poll(2) does not show: reopen it.
          if (++quiet_in_a_row_ >= 3) {
            lost = "no data for " +
                   std::to_string(quiet_in_a_row_ * options_.quiet_ms) + " ms";
            break;
          }
          ++restarts_;
          Event("no data for " + std::to_string(options_.quiet_ms) +
                " ms; restarting the stream");
          glove_.StopStreaming();
          glove_.StartStreaming();
          break;
      }
    } catch (const GloveError& e) {
      lost = e.what();
    }
    if (!lost.empty()) Reconnect(lost);
  }
  return false;
}

void GloveStream::Stop() {
  try {
    glove_.StopStreaming();
  } catch (const GloveError&) {
  }
  glove_.Close();
}

SampleReader::SampleReader(GloveStream* stream, RecordLog* log)
    : stream_(stream), log_(log), thread_([this] { Run(); }) {}

SampleReader::~SampleReader() {
  stream_->Cancel();
  thread_.join();
}

void SampleReader::Run() {
  try {
    Sample sample;
    while (stream_->Next(&sample)) {
      std::lock_guard<std::mutex> lock(mutex_);
      latest_ = sample;
      has_latest_ = true;
      queue_.push_back(std::move(sample));
      // A program that does not collect for a while keeps the last minute.
      if (queue_.size() > 6000) queue_.pop_front();
      arrived_.notify_all();
    }
  } catch (const GloveError& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = e.what();
    failed_ = true;
    arrived_.notify_all();
  }
}

void SampleReader::set_label(const std::string& label) {
  if (log_ != nullptr) log_->set_label(label);
}

std::vector<Sample> SampleReader::Collect(int n, double after,
                                          double timeout_seconds) {
  std::vector<Sample> out;
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::duration<double>(timeout_seconds);
  std::unique_lock<std::mutex> lock(mutex_);
  while (static_cast<int>(out.size()) < n) {
    while (!queue_.empty() && static_cast<int>(out.size()) < n) {
      if (queue_.front().host_time >= after) out.push_back(std::move(queue_.front()));
      queue_.pop_front();
    }
    if (static_cast<int>(out.size()) >= n) break;
    if (failed_) throw GloveError(GloveError::Kind::kPort, error_);
    if (arrived_.wait_until(lock, until) == std::cv_status::timeout) break;
  }
  return out;
}

bool SampleReader::Latest(Sample* sample) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (failed_) throw GloveError(GloveError::Kind::kPort, error_);
  if (!has_latest_) return false;
  *sample = latest_;
  has_latest_ = false;
  return true;
}

}  // namespace glove
}  // namespace dag
