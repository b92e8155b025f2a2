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
  EXPECT_EQ(Send({'T', 0x00, 0x00, 0x00, 0x01}), (Bytes{'T', 'e', 'n', 0}));
  // 10 ticks = 87 us: shorter than one 24-byte record takes at 115200 baud.
  EXPECT_EQ(Send({'T', 0x00, 0x0a, 0x00, 0x01}), (Bytes{'T', 'e', 's', 0}));
  EXPECT_DOUBLE_EQ(unit_.period(), 0.01);  // unchanged
}

TEST_F(UnitTest, FlagsAndTheRecordExtras) {
  EXPECT_EQ(Send({'F', 1}), (Bytes{'F', 0}));
  EXPECT_TRUE(unit_.filter());
  EXPECT_EQ(Send({'F', 2}), (Bytes{'F', 'e', 'n', 0}));
  EXPECT_EQ(Send({'U', 1}), (Bytes{'U', 0}));
  EXPECT_EQ(Send({'D', 1}), (Bytes{'D', 0}));
  const Bytes r = Send({'G'}, 2.5);
  ASSERT_EQ(r.size(), 30u);
  EXPECT_EQ(r[1], 12);  // 10 + k + 2 whole seconds
  EXPECT_EQ(DecodeTimestamp(&r[23]), 2500u);
  EXPECT_EQ(r[28], kStatusPluggedIn);
  EXPECT_EQ(r[29], 0);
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

TEST_F(UnitTest, UnpluggedGlove) {
  unit_.set_plugged_in(false);
  EXPECT_EQ(Send({'G'}), (Bytes{'G', 'e', 'g', 0}));
  EXPECT_EQ(Send({'?', 'G'}), (Bytes{'?', 'G', kGloveInitialised, 0}));
  EXPECT_EQ(Send({'S'}, 0.0), (Bytes{'S', 'e', 'g', 0}));
  unit_.set_plugged_in(true);
  EXPECT_EQ(Advance(0.01), Record22('S'));
}

TEST_F(UnitTest, RestartAnswersAfterItsDelayAndResetsSettings) {
  Send({'D', 1});
  EXPECT_EQ(Send({kCtrlR}, 10.0), (Bytes{kCtrlR}));
  EXPECT_TRUE(unit_.restarting());
  EXPECT_TRUE(Send({'G'}, 10.5).empty());  // ignored while restarting
  EXPECT_TRUE(Advance(10.0 + kRestartSeconds - 0.01).empty());
  EXPECT_EQ(Advance(10.0 + kRestartSeconds), (Bytes{0}));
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
