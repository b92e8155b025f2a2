// The driver against a unit written here from design/cyberglove.md alone
// ("What real clients send and expect"), not from the project's simulated
// unit: literal reply bytes on a pseudo-terminal. Records with errors after the
// sensor bytes, two bytes after the status byte, the manual's timestamp, the
// restart's "\r\n" 0x00, and setting replies that echo their arguments.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "dag/glove/cyberglove.h"
#include "dag/glove/pty.h"
#include "dag/glove/stream.h"

namespace dag {
namespace glove {
namespace {

using Bytes = std::vector<uint8_t>;

// Sensor k of record i reads 20 + k + i.
Bytes Sensors(int i) {
  Bytes raw;
  for (int k = 0; k < 22; ++k) raw.push_back(static_cast<uint8_t>(20 + k + i));
  return raw;
}

Bytes Cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// A unit on a pty that answers from literal bytes. `stream` is what it sends
// after 'S', one record a millisecond, the last one repeated until 0x03.
class FactsUnit {
 public:
  struct Script {
    Bytes poll;                   // the reply to 'G'
    std::vector<Bytes> stream;    // the records after 'S'
    bool echo_arguments = false;  // "T w1 w2 0x00" rather than "T 0x00"
  };

  FactsUnit(const std::string& link, Script script)
      : pty_(link), script_(std::move(script)), thread_([this] { Run(); }) {}
  ~FactsUnit() {
    stop_ = true;
    thread_.join();
  }
  std::string heard() {
    std::lock_guard<std::mutex> lock(mutex_);
    return std::string(heard_.begin(), heard_.end());
  }

 private:
  void Send(const Bytes& b) { pty_.Write(b.data(), b.size()); }

  // The reply to the command at the front of pending_; false if incomplete.
  bool Answer() {
    const uint8_t c = pending_[0];
    size_t used = 1;
    auto setting = [&](size_t args) {
      if (pending_.size() < 1 + args) return false;
      used = 1 + args;
      Bytes reply = {c};
      if (script_.echo_arguments) {
        reply.insert(reply.end(), pending_.begin() + 1,
                     pending_.begin() + 1 + args);
      }
      reply.push_back(0);
      Send(reply);
      return true;
    };
    switch (c) {
      case 0x03:
        streaming_ = false;
        Send({0x03, 0});
        break;
      case '?':
        if (pending_.size() < 2) return false;
        used = 2;
        if (pending_[1] == 'S')
          Send({'?', 'S', 22, 0});
        else
          Send({'?', pending_[1], 'e', '?', 0});
        break;
      case 'T':
        if (!setting(4)) return false;
        break;
      case 'U':
      case 'D':
      case 'F':
        if (!setting(1)) return false;
        break;
      case 'G':
        Send(script_.poll);
        break;
      case 'S':
        streaming_ = true;
        next_ = 0;
        break;
      case 0x12:
        // The echo, then, when ready, "\r\n" and 0x00.
        Send({0x12});
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        Send({'\r', '\n', 0});
        break;
      default:
        Send({c, 'e', '?', 0});
    }
    pending_.erase(pending_.begin(), pending_.begin() + used);
    return true;
  }

  void Run() {
    uint8_t buffer[256];
    while (!stop_) {
      if (pty_.Wait(0.001) & 1) {
        const size_t n = pty_.Read(buffer, sizeof(buffer));
        {
          std::lock_guard<std::mutex> lock(mutex_);
          heard_.insert(heard_.end(), buffer, buffer + n);
        }
        for (size_t i = 0; i < n; ++i) {
          if (streaming_ && buffer[i] != 0x03) continue;
          pending_.push_back(buffer[i]);
          while (!pending_.empty() && Answer()) {
          }
        }
      }
      if (streaming_ && !script_.stream.empty()) {
        Send(script_.stream[std::min(next_, script_.stream.size() - 1)]);
        ++next_;
      }
    }
  }

  PseudoTerminal pty_;
  Script script_;
  std::atomic<bool> stop_{false};
  bool streaming_ = false;
  size_t next_ = 0;
  Bytes pending_;
  std::mutex mutex_;
  Bytes heard_;
  std::thread thread_;
};

std::string Link(const char* name) {
  return ::testing::TempDir() + "/" + name + "-" + std::to_string(::getpid());
}

const Bytes kEnd = {0};

TEST(FactsUnit, ErrorsInsideCompleteRecords) {
  FactsUnit::Script script;
  // Two samples, three records of an unplugged glove, two sampled too fast,
  // then samples again.
  const Bytes eg = Cat({{'S'}, Sensors(0), {'e', 'g', 0}});
  const Bytes es = Cat({{'S'}, Sensors(5), {'e', 's', 0}});
  script.stream = {Cat({{'S'}, Sensors(1), kEnd}),
                   Cat({{'S'}, Sensors(2), kEnd}),
                   eg,
                   eg,
                   eg,
                   es,
                   es,
                   Cat({{'S'}, Sensors(3), kEnd})};
  script.poll = Cat({{'G'}, Sensors(0), {'e', 'g', 0}});
  const std::string link = Link("facts-errors");
  FactsUnit unit(link, script);
  CyberGlove glove;
  glove.Open(link);
  try {
    glove.Poll();
    FAIL() << "no error";
  } catch (const GloveError& e) {
    EXPECT_EQ(e.kind(), GloveError::Kind::kUnplugged);
    EXPECT_NE(std::string(e.what()).find("glove not plugged in"),
              std::string::npos);
  }
  glove.StartStreaming();
  Sample s;
  uint8_t error = 0;
  ASSERT_EQ(glove.ReadStreamed(&s, &error, 1000), CyberGlove::Read::kSample);
  EXPECT_EQ(s.raw, Sensors(1));
  ASSERT_EQ(glove.ReadStreamed(&s, &error, 1000), CyberGlove::Read::kSample);
  EXPECT_EQ(s.raw, Sensors(2));
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(glove.ReadStreamed(&s, &error, 1000), CyberGlove::Read::kError);
    EXPECT_EQ(error, 'g');
  }
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(glove.ReadStreamed(&s, &error, 1000), CyberGlove::Read::kError);
    EXPECT_EQ(error, 's');
    EXPECT_EQ(s.raw, Sensors(5));
  }
  ASSERT_EQ(glove.ReadStreamed(&s, &error, 1000), CyberGlove::Read::kSample);
  EXPECT_EQ(s.raw, Sensors(3));
  EXPECT_EQ(glove.parser().bad_records(), 0);
  glove.Close();
}

TEST(FactsUnit, AnUnpluggedGloveIsReportedNotRestarted) {
  // 300 records of "eg" (0.3 s): the session says so, waits, and goes on with
  // the samples after it, never restarting the stream or reconnecting.
  FactsUnit::Script script;
  script.stream.push_back(Cat({{'S'}, Sensors(1), kEnd}));
  for (int i = 0; i < 300; ++i)
    script.stream.push_back(Cat({{'S'}, Sensors(0), {'e', 'g', 0}}));
  script.stream.push_back(Cat({{'S'}, Sensors(2), kEnd}));
  const std::string link = Link("facts-unplugged");
  FactsUnit unit(link, script);
  std::vector<std::string> events;
  GloveStream::Options options;
  options.quiet_ms = 100;
  GloveStream stream(
      link, options, [&](const std::string& e) { events.push_back(e); },
      nullptr);
  stream.Start();
  Sample s;
  ASSERT_TRUE(stream.Next(&s));
  EXPECT_EQ(s.raw, Sensors(1));
  ASSERT_TRUE(stream.Next(&s));
  EXPECT_EQ(s.raw, Sensors(2));
  EXPECT_EQ(stream.unplugged_records(), 300);
  EXPECT_EQ(stream.restarts(), 0);
  EXPECT_EQ(stream.reconnects(), 0);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_NE(events[0].find("glove not plugged in"), std::string::npos)
      << events[0];
  EXPECT_NE(events[1].find("plugged in again"), std::string::npos) << events[1];
  // The session sets the records' shape itself: no timestamp, no status byte
  // (a unit another program left with them on would send other records).
  const std::string heard = unit.heard();
  EXPECT_NE(heard.find(std::string("D\0", 2)), std::string::npos);
  EXPECT_NE(heard.find(std::string("U\0", 2)), std::string::npos);
  stream.Stop();
}

TEST(FactsUnit, TwoBytesAfterTheStatusByte) {
  // Status byte 0x85 (bit 7, the light, plugged in), then two more bytes.
  FactsUnit::Script script;
  for (int i = 0; i < 20; ++i) {
    script.stream.push_back(Cat({{'S'}, Sensors(i), {0x85, 0x11, 0x22, 0}}));
  }
  script.poll = Cat({{'G'}, Sensors(7), {0x85, 0x11, 0x22, 0}});
  const std::string link = Link("facts-extra");
  FactsUnit unit(link, script);
  CyberGlove glove;
  glove.Open(link);
  glove.SetStatusByte(true);
  const Sample polled = glove.Poll();
  EXPECT_EQ(polled.raw, Sensors(7));
  EXPECT_EQ(polled.status, 0x85);
  EXPECT_EQ(glove.format().extra, 2);
  glove.StartStreaming();
  for (int i = 0; i < 19; ++i) {
    Sample s;
    uint8_t error = 0;
    ASSERT_EQ(glove.ReadStreamed(&s, &error, 1000), CyberGlove::Read::kSample)
        << i;
    EXPECT_EQ(s.raw, Sensors(i));
    EXPECT_EQ(s.status, 0x85);
  }
  EXPECT_EQ(glove.parser().bad_records(), 0);
  glove.Close();
}

TEST(FactsUnit, TwoBytesAfterTheStatusByteWhileStreamingOnly) {
  // No poll first: the parser finds the length from the records themselves.
  FactsUnit::Script script;
  for (int i = 0; i < 30; ++i) {
    script.stream.push_back(Cat({{'S'}, Sensors(i), {0x85, 0x11, 0x22, 0}}));
  }
  const std::string link = Link("facts-extra-stream");
  FactsUnit unit(link, script);
  CyberGlove glove;
  glove.Open(link);
  glove.SetStatusByte(true);
  glove.StartStreaming();
  Sample s;
  uint8_t error = 0;
  ASSERT_EQ(glove.ReadStreamed(&s, &error, 1000), CyberGlove::Read::kSample);
  const int first = s.raw[0] - 20;
  EXPECT_LE(first, RecordParser::kAdoptLength);
  EXPECT_EQ(s.raw, Sensors(first));
  for (int i = first + 1; i < 29; ++i) {
    ASSERT_EQ(glove.ReadStreamed(&s, &error, 1000), CyberGlove::Read::kSample);
    EXPECT_EQ(s.raw, Sensors(i));
  }
  glove.Close();
}

TEST(FactsUnit, TheManualsTimestamp) {
  // Flags 0x09: bytes 0 and 3 of the count were 0 (sent as 1); the count
  // least significant byte first: 0x00, 0x23, 0x01, 0x00 = 0x00012300 = 74496
  // ticks of 8.68048 us = 0.646662... s. Then 0x04030201 = 67305985 ticks.
  FactsUnit::Script script;
  script.poll =
      Cat({{'G'}, Sensors(0), {0x09, 0x01, 0x23, 0x01, 0x01, 0x85, 0}});
  script.stream = {
      Cat({{'S'}, Sensors(1), {0x00 | 0x80, 0x01, 0x02, 0x03, 0x04, 0x85, 0}})};
  const std::string link = Link("facts-timestamp");
  FactsUnit unit(link, script);
  CyberGlove glove;
  glove.Open(link);
  glove.SetTimestamp(true);
  glove.SetStatusByte(true);
  const Sample polled = glove.Poll();
  EXPECT_EQ(polled.ticks, 74496u);
  EXPECT_NEAR(polled.timestamp, 0.6466610, 1e-6);
  EXPECT_EQ(polled.status, 0x85);
  glove.StartStreaming();
  Sample s;
  uint8_t error = 0;
  ASSERT_EQ(glove.ReadStreamed(&s, &error, 1000), CyberGlove::Read::kSample);
  EXPECT_EQ(s.ticks, 67305985u);
  EXPECT_NEAR(s.timestamp, 584.2481, 1e-3);
  EXPECT_EQ(s.raw, Sensors(1));
  glove.Close();
}

TEST(FactsUnit, TheRestartReplyAndArgumentEchoes) {
  FactsUnit::Script script;
  script.poll = Cat({{'G'}, Sensors(4), kEnd});
  script.echo_arguments = true;
  const std::string link = Link("facts-restart");
  FactsUnit unit(link, script);
  CyberGlove glove;
  glove.Open(link);
  // "T 0x04 0x80 0x00 0x01 0x00", "F 0x00 0x00": either framing is a reply.
  glove.SetSampleRate(100.0);
  glove.SetFilter(false);
  glove.SetTimestamp(false);
  glove.Restart();  // 0x12, then "\r\n" 0x00
  EXPECT_EQ(glove.Poll().raw, Sensors(4));
  EXPECT_NE(unit.heard().find('\x12'), std::string::npos);
  glove.Close();
}

}  // namespace
}  // namespace glove
}  // namespace dag
