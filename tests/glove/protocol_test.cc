// The record format and the parser that splits a byte stream into records.
#include "dag/glove/protocol.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace dag {
namespace glove {
namespace {

std::vector<uint8_t> Values(int n, int first) {
  std::vector<uint8_t> raw(n);
  for (int i = 0; i < n; ++i) raw[i] = static_cast<uint8_t>(first + i);
  return raw;
}

std::vector<Record> ParseAll(RecordParser* parser,
                             const std::vector<uint8_t>& bytes) {
  parser->Feed(bytes.data(), bytes.size());
  std::vector<Record> out;
  Record r;
  while (parser->Next(&r)) out.push_back(r);
  return out;
}

TEST(Protocol, RecordSizesAsInTheManual) {
  EXPECT_EQ(RecordFormat({18, false, false}).size(), 20);
  EXPECT_EQ(RecordFormat({22, false, false}).size(), 24);
  EXPECT_EQ(RecordFormat({22, true, true}).size(), 30);
}

TEST(Protocol, EncodeRecordBytes) {
  const std::vector<uint8_t> r =
      EncodeRecord('G', {18, false, false}, Values(18, 10), 0, 0);
  ASSERT_EQ(r.size(), 20u);
  EXPECT_EQ(r.front(), 'G');
  EXPECT_EQ(r[1], 10);
  EXPECT_EQ(r[18], 27);
  EXPECT_EQ(r.back(), 0);
  // Values outside 1..254 are clamped: 0 is the terminator.
  std::vector<uint8_t> raw = Values(18, 10);
  raw[0] = 0;
  raw[1] = 255;
  const std::vector<uint8_t> c = EncodeRecord('G', {18, false, false}, raw, 0, 0);
  EXPECT_EQ(c[1], 1);
  EXPECT_EQ(c[2], 254);
  EXPECT_EQ(EncodeErrorRecord('S', kErrorGloveUnplugged),
            (std::vector<uint8_t>{'S', 'e', 'g', 0}));
}

TEST(Protocol, TimestampAsTheManualSendsIt) {
  // A flags byte (bit i: byte i of the count was 0, sent as 1), then the
  // 32-bit count least significant byte first (cyberglove.md).
  uint8_t b[kTimestampBytes];
  EncodeTimestamp(0x00012300u, b);
  EXPECT_EQ(std::vector<uint8_t>(b, b + 5),
            (std::vector<uint8_t>{0x80 | 0x01 | 0x08, 0x01, 0x23, 0x01, 0x01}));
  EncodeTimestamp(0x04030201u, b);
  EXPECT_EQ(std::vector<uint8_t>(b, b + 5),
            (std::vector<uint8_t>{0x80, 0x01, 0x02, 0x03, 0x04}));
  // A unit whose flags byte has only the flag bits decodes the same.
  const uint8_t unit[kTimestampBytes] = {0x05, 0x01, 0x7f, 0x01, 0xaa};
  EXPECT_EQ(DecodeTimestamp(unit), 0xaa007f00u);
  for (uint32_t ticks : {0u, 1u, 255u, 256u, 65536u, 123456789u, 0xffffffffu}) {
    EncodeTimestamp(ticks, b);
    for (uint8_t v : b) EXPECT_NE(v, 0);
    EXPECT_EQ(DecodeTimestamp(b), ticks);
  }
}

TEST(Protocol, PeriodWords) {
  int w1 = 0, w2 = 0;
  PeriodWords(100.0, &w1, &w2);
  EXPECT_EQ(w1, 1152);
  EXPECT_EQ(w2, 1);
  PeriodWords(1.0, &w1, &w2);  // 115200 ticks: more than one word holds
  EXPECT_EQ(w1 * w2, 115200);
  EXPECT_LE(w1, 65535);
  EXPECT_THROW(PeriodWords(0.0, &w1, &w2), std::invalid_argument);
  EXPECT_THROW(PeriodWords(-5.0, &w1, &w2), std::invalid_argument);
}

TEST(Protocol, ParsesRecordsWithExtras) {
  const RecordFormat f{22, true, true};
  RecordParser parser('S', f);
  std::vector<uint8_t> bytes = EncodeRecord('S', f, Values(22, 1), 4242, 3);
  const std::vector<uint8_t> second = EncodeRecord('S', f, Values(22, 100), 4252, 1);
  bytes.insert(bytes.end(), second.begin(), second.end());
  const std::vector<Record> got = ParseAll(&parser, bytes);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].raw, Values(22, 1));
  EXPECT_EQ(got[0].ticks, 4242u);
  EXPECT_EQ(got[0].status, 0x80 | 3);  // bit 7 always set
  EXPECT_EQ(got[1].raw, Values(22, 100));
  EXPECT_EQ(got[1].ticks, 4252u);
  EXPECT_EQ(parser.bad_records(), 0);
}

TEST(Protocol, RecordsSplitAcrossFeeds) {
  const RecordFormat f{18, false, false};
  RecordParser parser('S', f);
  const std::vector<uint8_t> bytes = EncodeRecord('S', f, Values(18, 5), 0, 0);
  Record r;
  for (size_t i = 0; i + 1 < bytes.size(); ++i) {
    parser.Feed(&bytes[i], 1);
    EXPECT_FALSE(parser.Next(&r));
  }
  parser.Feed(&bytes.back(), 1);
  ASSERT_TRUE(parser.Next(&r));
  EXPECT_EQ(r.raw, Values(18, 5));
}

TEST(Protocol, SyncsOnLeadAndTerminator) {
  const RecordFormat f{22, false, false};
  RecordParser parser('S', f);
  std::vector<uint8_t> bytes = {0x11, 0x22, 0x00, 0x7f};  // noise before
  std::vector<uint8_t> a = EncodeRecord('S', f, Values(22, 30), 0, 0);
  a.erase(a.begin() + 5);  // a dropped byte: the wrong length
  bytes.insert(bytes.end(), a.begin(), a.end());
  const std::vector<uint8_t> b = EncodeRecord('S', f, Values(22, 60), 0, 0);
  bytes.insert(bytes.end(), b.begin(), b.end());
  const std::vector<Record> got = ParseAll(&parser, bytes);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].raw, Values(22, 60));
  EXPECT_EQ(parser.bad_records(), 1);
  EXPECT_EQ(parser.skipped_bytes(), 4 + 23);
}

TEST(Protocol, LostTerminatorKeepsTheSecondRecord) {
  const RecordFormat f{22, false, false};
  RecordParser parser('S', f);
  std::vector<uint8_t> a = EncodeRecord('S', f, Values(22, 30), 0, 0);
  a.pop_back();
  const std::vector<uint8_t> b = EncodeRecord('S', f, Values(22, 60), 0, 0);
  a.insert(a.end(), b.begin(), b.end());
  const std::vector<Record> got = ParseAll(&parser, a);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].raw, Values(22, 60));
}

TEST(Protocol, ErrorRecordsArePassedOn) {
  const RecordFormat f{22, false, false};
  RecordParser parser('S', f);
  std::vector<Record> got =
      ParseAll(&parser, EncodeErrorRecord('S', kErrorGloveUnplugged));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].error, kErrorGloveUnplugged);
  EXPECT_TRUE(got[0].raw.empty());
}

TEST(Protocol, ErrorsAfterTheSensorBytes) {
  // 'S' + sensor bytes + 'e' + code + 0x00 (cyberglove.md): the record is
  // complete, whatever the format says follows the sensors.
  for (const RecordFormat f : {RecordFormat{22, false, false}, RecordFormat{22, true, true},
                               RecordFormat{22, false, true, 2}}) {
    RecordParser parser('S', f);
    std::vector<uint8_t> bytes = {'S'};
    for (uint8_t v : Values(22, 40)) bytes.push_back(v);
    bytes.insert(bytes.end(), {'e', 's', 0, 'S'});
    for (uint8_t v : Values(22, 40)) bytes.push_back(v);
    bytes.insert(bytes.end(), {'e', 'g', 0});
    const std::vector<Record> got = ParseAll(&parser, bytes);
    ASSERT_EQ(got.size(), 2u);
    EXPECT_EQ(got[0].error, kErrorSamplingTooFast);
    EXPECT_EQ(got[0].raw, Values(22, 40));
    EXPECT_EQ(got[1].error, kErrorGloveUnplugged);
    EXPECT_EQ(parser.bad_records(), 0);
  }
  EXPECT_EQ(EncodeErrorRecord('S', 'g', Values(18, 1)).size(), 18u + 4);
}

TEST(Protocol, FollowsAUnitThatAddsBytes) {
  // Two bytes after the status byte: once they keep coming the parser takes
  // them, and the sensor bytes and the status are where they were.
  const RecordFormat sent{22, false, true, 2};
  RecordParser parser('S', RecordFormat{22, false, true});
  std::vector<Record> got;
  for (int i = 0; i < 10; ++i) {
    const std::vector<uint8_t> r =
        EncodeRecord('S', sent, Values(22, 10 + i), 0, kStatusPluggedIn);
    for (const Record& x : ParseAll(&parser, r)) got.push_back(x);
  }
  ASSERT_EQ(got.size(), 10u - RecordParser::kAdoptLength + 1);
  EXPECT_EQ(got[0].raw, Values(22, 10 + RecordParser::kAdoptLength - 1));
  EXPECT_EQ(got[0].status, 0x81);
  EXPECT_EQ(parser.format().extra, 2);
  EXPECT_EQ(parser.bad_records(), RecordParser::kAdoptLength - 1);
  // A record of the old length now and then (a dropped byte) is not followed.
  std::vector<uint8_t> shorter = EncodeRecord('S', sent, Values(22, 90), 0, 1);
  shorter.erase(shorter.begin() + 3);
  ParseAll(&parser, shorter);
  EXPECT_EQ(ParseAll(&parser, EncodeRecord('S', sent, Values(22, 91), 0, 1)).size(), 1u);
  EXPECT_EQ(parser.format().extra, 2);
}

TEST(Protocol, ResetDropsRecordsNotYetHandedOut) {
  // Records parsed from one read but not taken before a stop belong to the
  // stream that ended: none of them comes out after it.
  const RecordFormat f{22, false, false};
  RecordParser parser('S', f);
  std::vector<uint8_t> bytes = EncodeRecord('S', f, Values(22, 1), 0, 0);
  const std::vector<uint8_t> second = EncodeRecord('S', f, Values(22, 2), 0, 0);
  bytes.insert(bytes.end(), second.begin(), second.end());
  bytes.push_back('S');  // and a partial one
  parser.Feed(bytes.data(), bytes.size());
  Record r;
  ASSERT_TRUE(parser.Next(&r));
  parser.Reset();
  EXPECT_FALSE(parser.Next(&r));
  const std::vector<uint8_t> third = EncodeRecord('S', f, Values(22, 3), 0, 0);
  const std::vector<Record> got = ParseAll(&parser, third);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].raw, Values(22, 3));
}

TEST(Protocol, LeadByteAsSensorValue) {
  // 'S' (83) and 'e' (101) are ordinary sensor values inside a record.
  const RecordFormat f{18, false, false};
  RecordParser parser('S', f);
  std::vector<uint8_t> raw(18, 'S');
  raw[0] = 'e';
  const std::vector<Record> got = ParseAll(&parser, EncodeRecord('S', f, raw, 0, 0));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].raw, raw);
}

TEST(Protocol, RandomCorruptionNeverYieldsAWrongRecord) {
  // Each record carries values of its own, so a record the parser hands out
  // must be one that was sent, in order: nothing made up from the pieces of
  // records that lost a byte (a sensor byte or a terminator).
  const RecordFormat f{22, false, false};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto values = [](int i) {
    std::vector<uint8_t> raw(22);
    for (int k = 0; k < 22; ++k) raw[k] = static_cast<uint8_t>(1 + (i * 7 + k * 13) % 254);
    return raw;
  };
  std::vector<uint8_t> stream;
  const int sent = 2000;
  for (int i = 0; i < sent; ++i) {
    for (uint8_t b : EncodeRecord('S', f, values(i), 0, 0)) {
      if (u(rng) < 0.002) continue;  // dropped
      stream.push_back(b);
    }
  }
  RecordParser parser('S', f);
  const std::vector<Record> got = ParseAll(&parser, stream);
  EXPECT_GT(static_cast<int>(got.size()), sent * 9 / 10);
  EXPECT_GT(parser.bad_records(), 0);
  int next = 0;
  for (const Record& r : got) {
    while (next < sent && values(next) != r.raw) ++next;
    ASSERT_LT(next, sent) << "a record that was never sent";
    ++next;
  }
}

}  // namespace
}  // namespace glove
}  // namespace dag
