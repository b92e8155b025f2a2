// The driver over libserial against the simulated unit on a pseudo-terminal,
// both in this process (the unit served by a thread).
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "dag/glove/cyberglove.h"
#include "dag/glove/stream.h"
#include "dag/glove/unit_server.h"

namespace dag {
namespace glove {
namespace {

void Source(double, std::vector<uint8_t>* raw) {
  for (size_t k = 0; k < raw->size(); ++k) {
    (*raw)[k] = static_cast<uint8_t>(40 + 3 * k);
  }
}

std::vector<uint8_t> Expected(int n) {
  std::vector<uint8_t> raw(n);
  Source(0.0, &raw);
  return raw;
}

std::string TempLink(const char* name) {
  return ::testing::TempDir() + "/" + name + "-" + std::to_string(::getpid());
}

// The unit on a pseudo-terminal, served until the fixture ends.
class Served {
 public:
  Served(int sensors, const std::string& link, Faults faults = Faults(),
         double speed = 1.0)
      : unit_({sensors, 100.0, kDefaultBaud, true}, Source),
        server_(&unit_, link, faults, speed),
        thread_([this] { server_.Serve(1e9); }) {}
  ~Served() {
    server_.Stop();
    thread_.join();
  }
  SimulatedUnit& unit() { return unit_; }

 private:
  SimulatedUnit unit_;
  UnitServer server_;
  std::thread thread_;
};

TEST(Driver, OpensAndQueries) {
  const std::string link = TempLink("glove-open");
  Served served(22, link);
  CyberGlove glove;
  glove.Open(link);
  EXPECT_EQ(glove.sensors(), 22);
  EXPECT_EQ(glove.QueryGloveStatus(), kGloveReady);
  EXPECT_TRUE(glove.QueryRightHanded());
  EXPECT_NE(glove.QueryInfo().find("CyberGlove"), std::string::npos);
  glove.Close();
}

TEST(Driver, PollWithTimestampAndStatus) {
  const std::string link = TempLink("glove-poll");
  Served served(18, link);
  CyberGlove glove;
  glove.Open(link);
  EXPECT_EQ(glove.sensors(), 18);
  Sample s = glove.Poll();
  EXPECT_EQ(s.raw, Expected(18));
  glove.SetTimestamp(true);
  glove.SetStatusByte(true);
  glove.SetFilter(true);
  s = glove.Poll();
  EXPECT_EQ(s.raw, Expected(18));
  EXPECT_EQ(s.status, 0x80 | kStatusLight | kStatusPluggedIn);
  const Sample later = glove.Poll();
  EXPECT_GT(later.ticks, s.ticks);
  EXPECT_DOUBLE_EQ(later.timestamp, later.ticks * 8.68048e-6);
  glove.Close();
}

TEST(Driver, StreamsAndStops) {
  const std::string link = TempLink("glove-stream");
  Served served(22, link);
  CyberGlove glove;
  glove.Open(link);
  glove.SetSampleRate(200.0);
  glove.StartStreaming();
  int samples = 0;
  for (int i = 0; i < 20; ++i) {
    Sample s;
    uint8_t error = 0;
    ASSERT_EQ(glove.ReadStreamed(&s, &error, 2000), CyberGlove::Read::kSample);
    EXPECT_EQ(s.raw, Expected(22));
    ++samples;
  }
  EXPECT_EQ(samples, 20);
  glove.StopStreaming();
  EXPECT_FALSE(glove.streaming());
  // The unit answers commands again.
  EXPECT_EQ(glove.QuerySensors(), 22);
  glove.Close();
}

TEST(Driver, ErrorRepliesAreReportedByKind) {
  const std::string link = TempLink("glove-errors");
  Served served(22, link);
  CyberGlove glove;
  glove.Open(link);
  // 'es' in the records: one tick is shorter than a record takes on the line.
  glove.SetSamplePeriod(1, 1);
  glove.StartStreaming();
  {
    Sample s;
    uint8_t error = 0;
    ASSERT_EQ(glove.ReadStreamed(&s, &error, 2000), CyberGlove::Read::kError);
    EXPECT_EQ(error, kErrorSamplingTooFast);
    EXPECT_EQ(s.raw, Expected(22));  // the record is complete
  }
  glove.StopStreaming();
  try {
    glove.SetSamplePeriod(70000, 1);
    FAIL() << "no error";
  } catch (const std::invalid_argument&) {
  }
  glove.SetSampleRate(100.0);
  served.unit().set_plugged_in(false);
  try {
    glove.Poll();
    FAIL() << "no error";
  } catch (const GloveError& e) {
    EXPECT_EQ(e.kind(), GloveError::Kind::kUnplugged);
    EXPECT_NE(std::string(e.what()).find("not plugged in"), std::string::npos);
  }
  EXPECT_EQ(glove.QueryGloveStatus(), kGloveInitialised);
  glove.StartStreaming();
  Sample s;
  uint8_t error = 0;
  ASSERT_EQ(glove.ReadStreamed(&s, &error, 2000), CyberGlove::Read::kError);
  EXPECT_EQ(error, kErrorGloveUnplugged);
  served.unit().set_plugged_in(true);
  CyberGlove::Read r = CyberGlove::Read::kError;
  for (int i = 0; i < 10 && r == CyberGlove::Read::kError; ++i) {
    r = glove.ReadStreamed(&s, &error, 2000);
  }
  EXPECT_EQ(r, CyberGlove::Read::kSample);
  glove.Close();
}

TEST(Driver, RestartWaitsForItsTerminator) {
  const std::string link = TempLink("glove-restart");
  // The unit's clock at 20x: its 1.75 s restart in a twentieth of that.
  Served served(22, link, Faults(), 20.0);
  CyberGlove glove;
  glove.Open(link);
  glove.SetTimestamp(true);
  glove.Restart();
  EXPECT_FALSE(glove.format().timestamp);
  EXPECT_EQ(glove.Poll().raw, Expected(22));
  glove.Close();
}

TEST(Driver, ResyncsThroughDroppedBytesAndGarbage) {
  const std::string link = TempLink("glove-faults");
  Faults faults;
  faults.drop_bytes = 0.003;
  faults.garbage = 0.05;
  faults.seed = 3;
  Served served(22, link, faults);
  CyberGlove glove;
  CyberGlove::Options options;
  options.timeout_ms = 300;
  // Opening may meet a garbled reply; a session retries (GloveStream).
  for (int attempt = 0;; ++attempt) {
    try {
      glove.Open(link, options);
      break;
    } catch (const GloveError& e) {
      ASSERT_LT(attempt, 20) << e.what();
    }
  }
  glove.SetSampleRate(400.0);
  glove.StartStreaming();
  int good = 0;
  for (int i = 0; i < 400; ++i) {
    Sample s;
    uint8_t error = 0;
    if (glove.ReadStreamed(&s, &error, 2000) == CyberGlove::Read::kSample) {
      EXPECT_EQ(s.raw, Expected(22));
      ++good;
    }
  }
  EXPECT_EQ(good, 400);
  EXPECT_GT(glove.parser().bad_records() + glove.parser().skipped_bytes(), 0);
  glove.Close();
}

TEST(Driver, TimeoutWhenNothingAnswers) {
  // A pseudo-terminal with nobody behind it.
  const std::string link = TempLink("glove-silent");
  PseudoTerminal pty(link);
  CyberGlove glove;
  CyberGlove::Options options;
  options.timeout_ms = 100;
  try {
    glove.Open(link, options);
    FAIL() << "no error";
  } catch (const GloveError& e) {
    EXPECT_EQ(e.kind(), GloveError::Kind::kTimeout);
    EXPECT_NE(std::string(e.what()).find("no reply to '?S'"), std::string::npos);
  }
  glove.Close();
}

TEST(Driver, MissingPortIsAPortError) {
  CyberGlove glove;
  try {
    glove.Open("/nonexistent/glove");
    FAIL() << "no error";
  } catch (const GloveError& e) {
    EXPECT_EQ(e.kind(), GloveError::Kind::kPort);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/glove"), std::string::npos);
  }
}

}  // namespace
}  // namespace glove
}  // namespace dag

namespace dag {
namespace glove {
namespace {

TEST(Driver, LostPortIsAPortError) {
  const std::string link = TempLink("glove-lost");
  Faults faults;
  faults.disconnect_every = 1.0;  // the link goes down from 0.5 s to 1 s
  faults.disconnect_for = 0.5;
  Served served(22, link, faults);
  CyberGlove glove;
  glove.Open(link);
  glove.StartStreaming();
  bool lost = false;
  for (int i = 0; i < 200 && !lost; ++i) {
    Sample s;
    uint8_t error = 0;
    try {
      glove.ReadStreamed(&s, &error, 2000);
    } catch (const GloveError& e) {
      EXPECT_EQ(e.kind(), GloveError::Kind::kPort) << e.what();
      EXPECT_NE(std::string(e.what()).find("lost: the line hung up"),
                std::string::npos) << e.what();
      lost = true;
    }
  }
  EXPECT_TRUE(lost);
  glove.Close();
}

}  // namespace
}  // namespace glove
}  // namespace dag

namespace dag {
namespace glove {
namespace {

std::string ReadFile(const std::string& path) {
  std::string text;
  if (std::FILE* f = std::fopen(path.c_str(), "r")) {
    char buffer[4096];
    size_t n = 0;
    while ((n = std::fread(buffer, 1, sizeof(buffer), f)) > 0) text.append(buffer, n);
    std::fclose(f);
  }
  return text;
}

// The sample lines of a record log (the others are "# " events).
int SampleLines(const std::string& text) {
  int n = 0;
  size_t at = 0;
  while (at < text.size()) {
    const size_t end = text.find('\n', at);
    if (text.compare(at, 2, "# ") != 0) ++n;
    if (end == std::string::npos) break;
    at = end + 1;
  }
  return n;
}

// A session through an unplugged glove and a lost port: every sample that
// arrives is right, the events are reported, and one log holds it all, each
// sample on disk as soon as it is returned. The test waits for the events, not
// for a time: the faults come on the simulated unit's clock, and the loop ends
// when each has happened (two minutes is only the limit of a broken session).
TEST(Stream, SurvivesUnplugAndReconnect) {
  const std::string link = TempLink("glove-session");
  const std::string log_path = link + ".log";
  Faults faults;
  faults.unplug_every = 0.8;  // unplugged 0.5..0.8 s, 1.3..1.6 s, ...
  faults.unplug_for = 0.3;
  faults.disconnect_every = 1.9;  // the port gone 1.5..1.9 s, ...
  faults.disconnect_for = 0.4;
  Served served(22, link, faults);
  std::vector<std::string> events;
  auto has = [&](const char* text) {
    for (const std::string& e : events) {
      if (e.find(text) != std::string::npos) return true;
    }
    return false;
  };
  {
    RecordLog log(log_path);
    log.set_label("test");
    GloveStream::Options options;
    options.rate_hz = 200.0;
    options.quiet_ms = 200;
    GloveStream stream(link, options,
                       [&](const std::string& e) { events.push_back(e); }, &log);
    stream.Start();
    const double give_up = HostSeconds() + 120.0;
    int n = 0, after_reconnect = 0;
    while (stream.reconnects() < 1 || stream.unplugged_records() == 0 ||
           !has("plugged in again") || after_reconnect < 20) {
      ASSERT_LT(HostSeconds(), give_up) << "after " << n << " samples, "
                                        << stream.reconnects() << " reconnects";
      Sample s;
      ASSERT_TRUE(stream.Next(&s));
      ASSERT_EQ(s.raw, Expected(22));
      ++n;
      if (stream.reconnects() >= 1) ++after_reconnect;
      // Flushed as it arrives: the file holds every sample returned so far.
      if (n % 25 == 0) {
        ASSERT_EQ(SampleLines(ReadFile(log_path)), n);
      }
    }
    EXPECT_EQ(SampleLines(ReadFile(log_path)), n);
    stream.Stop();
  }
  EXPECT_TRUE(has("glove not plugged in"));
  EXPECT_TRUE(has("reconnected to"));
  const std::string text = ReadFile(log_path);
  EXPECT_NE(text.find("# "), std::string::npos);
  EXPECT_NE(text.find(" test 40 43 46"), std::string::npos);
  EXPECT_NE(text.find("reconnected to"), std::string::npos);
  // Samples after the reconnect go on in the same log.
  EXPECT_NE(text.find(" test 40", text.find("reconnected to")), std::string::npos);
  std::remove(log_path.c_str());
}

}  // namespace
}  // namespace glove
}  // namespace dag
