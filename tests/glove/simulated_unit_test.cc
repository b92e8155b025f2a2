// The simulated interface unit, byte for byte against design/cyberglove.md.
#include "dag/glove/simulated_unit.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace dag {
namespace glove {
namespace {

using Bytes = std::vector<uint8_t>;

// Sensor k reads 10 + k, plus the whole seconds of t (so records differ).
void Source(double t, std::vector<uint8_t>* raw) {
  for (size_t k = 0; k < raw->size(); ++k) {
    (*raw)[k] = static_cast<uint8_t>(10 + k + static_cast<int>(t));
  }
}

class UnitTest : public ::testing::Test {
 protected:
  explicit UnitTest(int sensors = 22)
      : unit_({sensors, 100.0, kDefaultBaud, true}, Source) {}
  Bytes Send(const Bytes& in, double t = 0.0) {
    Bytes out;
    unit_.Receive(in.data(), in.size(), t, &out);
    return out;
  }
  Bytes Advance(double t) {
    Bytes out;
    unit_.Advance(t, &out);
    return out;
  }
  SimulatedUnit unit_;
};

Bytes Record22(uint8_t lead, int add = 0) {
  Bytes r = {lead};
  for (int k = 0; k < 22; ++k) r.push_back(static_cast<uint8_t>(10 + k + add));
  r.push_back(0);
  return r;
}

TEST_F(UnitTest, PollReplyIsTheEchoSensorsAndTerminator) {
  EXPECT_EQ(Send({'G'}), Record22('G'));
}

TEST_F(UnitTest, Queries) {
  EXPECT_EQ(Send({'?', 'S'}), (Bytes{'?', 'S', 22, 0}));
  EXPECT_EQ(Send({'?', 'G'}), (Bytes{'?', 'G', 3, 0}));
  EXPECT_EQ(Send({'?', 'R'}), (Bytes{'?', 'R', 1, 0}));
  const Bytes info = Send({'?', 'i'});
  const std::string text(info.begin() + 2, info.end() - 1);
  EXPECT_NE(text.find("CyberGlove"), std::string::npos);
  EXPECT_EQ(info.back(), 0);
  EXPECT_EQ(Send({'?', 'x'}), (Bytes{'?', 'x', 'e', '?', 0}));
}

TEST_F(UnitTest, CommandBytesMayArriveOneByOne) {
  EXPECT_TRUE(Send({'?'}).empty());
  EXPECT_EQ(Send({'S'}), (Bytes{'?', 'S', 22, 0}));
  EXPECT_TRUE(Send({'T', 0x04}).empty());
  EXPECT_TRUE(Send({0x80, 0x00}).empty());
  EXPECT_EQ(Send({0x02}), (Bytes{'T', 0}));
  EXPECT_DOUBLE_EQ(unit_.period(), 1152.0 * 2 / 115200.0);
}

TEST_F(UnitTest, UnknownCommand) {
  EXPECT_EQ(Send({'X'}), (Bytes{'X', 'e', '?', 0}));
}

TEST_F(UnitTest, SamplePeriodAndItsErrors) {
  EXPECT_EQ(Send({'T', 0x04, 0x80, 0x00, 0x01}), (Bytes{'T', 0}));  // 1152, 1
  EXPECT_DOUBLE_EQ(unit_.period(), 0.01);
  // A zero word: as fast as the unit can (ViSTA's "T 0 0 0 0").
  EXPECT_EQ(Send({'T', 0x00, 0x00, 0x00, 0x00}), (Bytes{'T', 0}));
  EXPECT_EQ(unit_.period(), 0.0);
  // ... which is a 24-byte record of 10 bits a byte at 115200 baud.
  EXPECT_DOUBLE_EQ(unit_.RecordInterval(), 240.0 / 115200);
  EXPECT_EQ(Send({'t', ' ', '1', '1', '5', '2', ' ', '0', '\r'}), (Bytes{'t', 0}));
  EXPECT_EQ(unit_.period(), 0.0);
  EXPECT_EQ(Send({'t', ' ', '7', '0', '0', '0', '0', ' ', '1', '\r'}),
            (Bytes{'t', 'e', 'n', 0}));  // more than a word
  EXPECT_EQ(Send({'t', ' ', 'x', '\r'}), (Bytes{'t', 'e', 'n', 0}));
}

TEST_F(UnitTest, SamplingTooFastMarksEveryRecord) {
  // 10 ticks = 87 us: shorter than one 24-byte record takes at 115200 baud.
  // The unit sends as fast as the line carries, each record marked "es" after
  // its sensor bytes (cyberglove.md).
  EXPECT_EQ(Send({'T', 0x00, 0x0a, 0x00, 0x01}), (Bytes{'T', 0}));
  Bytes want = Record22('S');
  want.pop_back();
  want.insert(want.end(), {'e', 's', 0});
  EXPECT_EQ(Send({'S'}, 0.0), want);
  EXPECT_TRUE(Advance(0.002).empty());
  EXPECT_EQ(Advance(240.0 / 115200), want);
}

TEST_F(UnitTest, SettingsInTheirAsciiForms) {
  // Shadow's default set-up: "t 1152 1\r", "u 1\r"; then "d 1\r", "f 0\r".
  const std::string setup = "t 1152 1\ru 1\rd 1\rf 0\r";
  EXPECT_EQ(Send(Bytes(setup.begin(), setup.end())),
            (Bytes{'t', 0, 'u', 0, 'd', 0, 'f', 0}));
  EXPECT_DOUBLE_EQ(unit_.period(), 0.01);
  EXPECT_TRUE(unit_.format().status);
  EXPECT_TRUE(unit_.format().timestamp);
  EXPECT_FALSE(unit_.filter());
  EXPECT_EQ(Send({'u', ' ', '2', '\r'}), (Bytes{'u', 'e', 'n', 0}));
  EXPECT_EQ(Send({'?', 'U'}), (Bytes{'?', 'U', 1, 0}));
  EXPECT_EQ(Send({'?', 'D'}), (Bytes{'?', 'D', 1, 0}));
  EXPECT_EQ(Send({'?', 'T'}), (Bytes{'?', 'T', 0x04, 0x80, 0x00, 0x01, 0}));
  const std::string off = "u 0\rd 0\r";
  Send(Bytes(off.begin(), off.end()));
  EXPECT_EQ(Send({'?', 'U'}), (Bytes{'?', 'U', 0, 0}));
  EXPECT_EQ(Send({'?', 'D'}), (Bytes{'?', 'D', 0, 0}));
}

TEST_F(UnitTest, StartUpQueriesOfTheClients) {
  // ?K (sensor mask), ?P (parameters), ?N / N (enabled sensors), M (mask).
  EXPECT_EQ(Send({'?', 'K'}), (Bytes{'?', 'K', 0xff, 0xff, 0x3f, 0}));
  EXPECT_EQ(Send({'?', 'N'}), (Bytes{'?', 'N', 22, 0}));
  EXPECT_EQ(Send({'N'}), (Bytes{'N', 22, 0}));
  EXPECT_EQ(Send({'?', 'P'}), (Bytes{'?', 'P', 0x80, 0}));
  EXPECT_EQ(Send({'M', 0xff, 0xff, 0x3f}), (Bytes{'M', 0}));
  // Sensors 0..3 off: records carry the 18 others, ?S still says 22.
  EXPECT_EQ(Send({'M', 0xf0, 0xff, 0x3f}), (Bytes{'M', 0}));
  EXPECT_EQ(Send({'?', 'N'}), (Bytes{'?', 'N', 18, 0}));
  EXPECT_EQ(Send({'?', 'S'}), (Bytes{'?', 'S', 22, 0}));
  const Bytes g = Send({'G'});
  ASSERT_EQ(g.size(), 20u);
  EXPECT_EQ(g[1], 14);  // sensor 4 reads 10 + 4
  EXPECT_EQ(Send({'M', 0, 0, 0}), (Bytes{'M', 'e', 'n', 0}));
  EXPECT_EQ(Send({'F', 1}), (Bytes{'F', 0}));
  EXPECT_EQ(Send({'?', 'P'}), (Bytes{'?', 'P', 0x81, 0}));
}

TEST_F(UnitTest, FlagsAndTheRecordExtras) {
  EXPECT_EQ(Send({'F', 1}), (Bytes{'F', 0}));
  EXPECT_TRUE(unit_.filter());
  EXPECT_EQ(Send({'F', 2}), (Bytes{'F', 'e', 'n', 0}));
  EXPECT_EQ(Send({'U', 1}), (Bytes{'U', 0}));
  EXPECT_EQ(Send({'D', 1}), (Bytes{'D', 0}));
  // 2.5 s = 288002.3 ticks of 8.68048 us = 0x00046502: the flags byte says
  // byte 3 was 0 (sent as 1), then the count least significant byte first.
  const Bytes r = Send({'G'}, 2.5);
  ASSERT_EQ(r.size(), 30u);
  EXPECT_EQ(r[1], 12);  // 10 + k + 2 whole seconds
  EXPECT_EQ(Bytes(r.begin() + 23, r.begin() + 28),
            (Bytes{0x80 | 0x08, 0x02, 0x65, 0x04, 0x01}));
  // The status byte: bit 7 always, bit 2 the light, bit 0 plugged in.
  EXPECT_EQ(r[28], 0x85);
  EXPECT_EQ(r[29], 0);
}

TEST(UnitExtraBytes, TwoBytesAfterTheStatusByte) {
  SimulatedUnit::Options options;
  options.extra_bytes = 2;
  SimulatedUnit unit(options, Source);
  Bytes out;
  const Bytes u = {'u', ' ', '1', '\r', 'G'};
  unit.Receive(u.data(), u.size(), 0.0, &out);
  ASSERT_EQ(out.size(), 2u + 22 + 1 + 2 + 2);
  EXPECT_EQ(Bytes(out.begin(), out.begin() + 3), (Bytes{'u', 0, 'G'}));
  EXPECT_EQ(out[3 + 22], 0x85);
  EXPECT_NE(out[3 + 23], 0);
  EXPECT_NE(out[3 + 24], 0);
  EXPECT_EQ(out.back(), 0);
}

TEST_F(UnitTest, StreamingAtTheRateUntilCtrlC) {
  Bytes out = Send({'S'}, 0.0);
  EXPECT_EQ(out, Record22('S'));  // the first record at once
  EXPECT_TRUE(unit_.streaming());
  EXPECT_DOUBLE_EQ(unit_.NextEventTime(), 0.01);
  EXPECT_TRUE(Advance(0.005).empty());
  EXPECT_EQ(Advance(0.0101), Record22('S'));
  // Commands other than Ctrl-C and Ctrl-R are ignored while streaming.
  EXPECT_TRUE(Send({'?', 'S'}, 0.012).empty());
  EXPECT_EQ(unit_.ignored_bytes(), 2);
  EXPECT_EQ(Send({kCtrlC}, 0.015), (Bytes{kCtrlC, 0}));
  EXPECT_FALSE(unit_.streaming());
  EXPECT_TRUE(Advance(1.0).empty());
}

TEST_F(UnitTest, TheCaretFormStopsToo) {
  // Shadow's and asr's drivers send the two characters "^c".
  Send({'s', '\r'}, 0.0);
  EXPECT_TRUE(unit_.streaming());
  EXPECT_EQ(Send({'^'}, 0.001), Bytes());
  EXPECT_TRUE(unit_.streaming());
  EXPECT_EQ(Send({'c'}, 0.002), (Bytes{'^', 'c', 0}));
  EXPECT_FALSE(unit_.streaming());
  EXPECT_TRUE(Advance(1.0).empty());
  // A 'c' alone does not stop it.
  Send({'S'}, 2.0);
  Send({'c'}, 2.001);
  EXPECT_TRUE(unit_.streaming());
}

TEST_F(UnitTest, UnpluggedGlove) {
  // The record is complete: the sensor bytes, then "eg" (cyberglove.md).
  unit_.set_plugged_in(false);
  Bytes unplugged(1 + 22, kMinRaw);
  unplugged.insert(unplugged.end(), {'e', 'g', 0});
  unplugged[0] = 'G';
  EXPECT_EQ(Send({'G'}), unplugged);
  EXPECT_EQ(Send({'?', 'G'}), (Bytes{'?', 'G', kGloveInitialised, 0}));
  unplugged[0] = 'S';
  EXPECT_EQ(Send({'S'}, 0.0), unplugged);
  unit_.set_plugged_in(true);
  EXPECT_EQ(Advance(0.01), Record22('S'));
}

TEST_F(UnitTest, RestartAnswersAfterItsDelayAndResetsSettings) {
  Send({'D', 1});
  EXPECT_EQ(Send({kCtrlR}, 10.0), (Bytes{kCtrlR}));
  EXPECT_TRUE(unit_.restarting());
  EXPECT_TRUE(Send({'G'}, 10.5).empty());  // ignored while restarting
  EXPECT_TRUE(Advance(10.0 + kRestartSeconds - 0.01).empty());
  // When it is ready: "\r\n" and 0x00.
  EXPECT_EQ(Advance(10.0 + kRestartSeconds), (Bytes{'\r', '\n', 0}));
  EXPECT_FALSE(unit_.format().timestamp);
  EXPECT_EQ(Send({'G'}, 12.0).size(), 24u);
}

class Unit18Test : public UnitTest {
 protected:
  Unit18Test() : UnitTest(18) {}
};

TEST_F(Unit18Test, EighteenSensorRecord) {
  EXPECT_EQ(Send({'?', 'S'}), (Bytes{'?', 'S', 18, 0}));
  EXPECT_EQ(Send({'G'}).size(), 20u);
}

}  // namespace
}  // namespace glove
}  // namespace dag
