// A streaming session that survives what happens to a glove on a serial line:
// the glove unplugged from the interface unit (it waits for it), a silent line
// (it restarts the stream), a garbled reply, the port itself lost (it reopens
// the same path and goes on). Each event is reported once, as it happens, and
// written to the record log, which every sample is flushed to as it arrives.
#ifndef DAG_GLOVE_STREAM_H_
#define DAG_GLOVE_STREAM_H_

#include <atomic>
#include <cstdint>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "dag/glove/cyberglove.h"

namespace dag {
namespace glove {

// The --record log: a text file, one line per sample
//   <seconds> <label> <raw_0> ... <raw_n-1>
// (seconds since the log was opened, the label the program set, e.g. the
// calibration pose) and '#' lines for events ("# 12.30 reconnected").
class RecordLog {
 public:
  // Opens (truncating) `path`; an empty path logs nothing. Throws
  // std::runtime_error when the file cannot be written.
  explicit RecordLog(const std::string& path);
  ~RecordLog();
  RecordLog(const RecordLog&) = delete;
  RecordLog& operator=(const RecordLog&) = delete;

  bool enabled() const { return file_ != nullptr; }
  // Each call is flushed to the file before it returns; all may be called
  // from different threads.
  void set_label(std::string label);
  void WriteSample(const Sample& sample);
  void WriteEvent(const std::string& event);

 private:
  double Seconds() const;

  std::mutex mutex_;
  std::FILE* file_ = nullptr;
  std::string label_ = "-";
  double start_ = 0.0;
};

class GloveStream {
 public:
  struct Options {
    CyberGlove::Options glove;
    double rate_hz = 100.0;
    // A stream that is quiet this long is restarted ('^C', 'S').
    int quiet_ms = 500;
    // How long a lost port is retried before the session gives up.
    double reconnect_seconds = 30.0;
  };
  using Report = std::function<void(const std::string&)>;

  // `report` gets one line per event (stderr in the programs); `log` may be
  // null. Neither is owned.
  GloveStream(std::string path, Options options, Report report,
              RecordLog* log);
  ~GloveStream();

  // Opens the port (retrying for reconnect_seconds), sets the rate and starts
  // streaming. Throws GloveError when the port never opens.
  void Start();
  // The next sample, whatever happens on the way; false once Cancel() was
  // called. Throws GloveError (kPort) only when a lost port does not come back
  // within reconnect_seconds.
  bool Next(Sample* sample);
  // Makes Next return false soon (from another thread).
  void Cancel() { cancelled_ = true; }
  // Ctrl-C and close.
  void Stop();

  int sensors() const { return sensors_; }
  CyberGlove& glove() { return glove_; }
  int64_t samples() const { return samples_; }
  int64_t unplugged_records() const { return unplugged_records_; }
  // Records marked 'es' (their samples are handed out).
  int64_t too_fast_records() const { return too_fast_records_; }
  int64_t restarts() const { return restarts_; }
  int64_t reconnects() const { return reconnects_; }
  // Records dropped by the parser's resync (wrong length) so far.
  int64_t bad_records() const;

 private:
  void Event(const std::string& what);
  // Opens and starts streaming, retrying until the deadline; false if it
  // never worked (`last` gets the last error).
  bool OpenAndStream(double deadline, std::string* last);
  void Reconnect(const std::string& why);

  std::atomic<bool> cancelled_{false};
  std::string path_;
  Options options_;
  Report report_;
  RecordLog* log_;
  CyberGlove glove_;
  int sensors_ = 0;
  bool unplugged_ = false;
  int quiet_in_a_row_ = 0;
  int64_t samples_ = 0;
  int64_t unplugged_records_ = 0;
  int64_t too_fast_records_ = 0;
  int64_t restarts_ = 0;
  int64_t reconnects_ = 0;
  int64_t bad_records_before_ = 0;  // of earlier connections
};

// A GloveStream read on a thread of its own, so that the line is drained and
// every sample logged while the program waits for its user; the samples are
// handed out on request.
class SampleReader {
 public:
  // Starts reading (the stream must be started). Neither is owned.
  SampleReader(GloveStream* stream, RecordLog* log);
  // Stops the thread.
  ~SampleReader();
  SampleReader(const SampleReader&) = delete;
  SampleReader& operator=(const SampleReader&) = delete;

  // The label of the samples logged from now on.
  void set_label(const std::string& label);
  // Waits for n samples that arrived at or after host time `after` (earlier
  // ones are dropped), or until timeout_seconds pass; returns what came.
  // Rethrows the reading thread's GloveError if the stream failed.
  std::vector<Sample> Collect(int n, double after, double timeout_seconds);
  // The most recent sample, if one came since the last call.
  bool Latest(Sample* sample);

 private:
  void Run();

  GloveStream* stream_;
  RecordLog* log_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<Sample> queue_;
  bool has_latest_ = false;
  Sample latest_;
  std::string error_;  // what ended the thread
  bool failed_ = false;
  std::thread thread_;
};

}  // namespace glove
}  // namespace dag

#endif  // DAG_GLOVE_STREAM_H_
