#include "dag/glove/cyberglove.h"

#include <libserial/SerialPort.h>
#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

namespace dag {
namespace glove {
namespace {

LibSerial::BaudRate ToBaud(int baud) {
  switch (baud) {
    case 115200:
      return LibSerial::BaudRate::BAUD_115200;
    case 57600:
      return LibSerial::BaudRate::BAUD_57600;
    case 38400:
      return LibSerial::BaudRate::BAUD_38400;
    case 19200:
      return LibSerial::BaudRate::BAUD_19200;
    case 9600:
      return LibSerial::BaudRate::BAUD_9600;
    default:
      throw std::invalid_argument(
          "unsupported baud " + std::to_string(baud) +
          " (115200, 57600, 38400, 19200 or 9600)");
  }
}

std::string Printable(const std::vector<uint8_t>& bytes) {
  std::string s;
  for (uint8_t b : bytes) {
    if (b >= 0x20 && b < 0x7f) {
      s += static_cast<char>(b);
    } else {
      static const char* hex = "0123456789abcdef";
      s += "\\x";
      s += hex[b >> 4];
      s += hex[b & 15];
    }
  }
  return s;
}

}  // namespace

double HostSeconds() {
  return std::chrono::duration<double>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

CyberGlove::CyberGlove() : parser_('S', RecordFormat()) {}

CyberGlove::~CyberGlove() { Close(); }

bool CyberGlove::is_open() const { return port_ && port_->IsOpen(); }

void CyberGlove::Close() {
  if (!port_) return;
  try {
    if (streaming_ && port_->IsOpen()) {
      port_->WriteByte(static_cast<unsigned char>(kCtrlC));
      port_->DrainWriteBuffer();
    }
  } catch (const std::exception&) {
    // The port is going away anyway.
  }
  streaming_ = false;
  try {
    if (port_->IsOpen()) port_->Close();
  } catch (const std::exception&) {
    // libserial's Close restores the line settings, which fails on a line that
    // hung up, and leaves the port open -- and its destructor then calls Close
    // again and throws out of a noexcept destructor. Put a live terminal (a
    // throwaway pseudo-terminal's slave) behind the dead descriptor so that
    // the second Close succeeds.
    const int master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master >= 0 && grantpt(master) == 0 && unlockpt(master) == 0) {
      const int slave = ::open(ptsname(master), O_RDWR | O_NOCTTY);
      if (slave >= 0) {
        ::dup2(slave, port_->GetFileDescriptor());
        ::close(slave);
      }
      try {
        port_->Close();
      } catch (const std::exception&) {
      }
    }
    port_.reset();
    if (master >= 0) ::close(master);
  }
  port_.reset();
}

void CyberGlove::PortLost(const std::string& what) {
  streaming_ = false;
  throw GloveError(GloveError::Kind::kPort,
                   "serial port " + path_ + " lost: " + what);
}

void CyberGlove::Open(const std::string& path, const Options& options) {
  Close();
  const LibSerial::BaudRate baud = ToBaud(options.baud);
  path_ = path;
  options_ = options;
  port_ = std::make_unique<LibSerial::SerialPort>();
  try {
    port_->Open(path);
    port_->SetBaudRate(baud);
    port_->SetCharacterSize(LibSerial::CharacterSize::CHAR_SIZE_8);
    port_->SetParity(LibSerial::Parity::PARITY_NONE);
    port_->SetStopBits(LibSerial::StopBits::STOP_BITS_1);
    port_->SetFlowControl(LibSerial::FlowControl::FLOW_CONTROL_NONE);
  } catch (const std::exception& e) {
    port_.reset();
    throw GloveError(GloveError::Kind::kPort,
                     "cannot open serial port " + path + ": " + e.what());
  }
  // A unit left streaming by an earlier session: stop it, drop the rest.
  Send({kCtrlC});
  Drain(50);
  parser_ = RecordParser('S', RecordFormat{QuerySensors(), false, false});
}

void CyberGlove::SendBytes(const std::vector<uint8_t>& bytes) {
  if (!is_open()) {
    throw GloveError(GloveError::Kind::kPort, "serial port is not open");
  }
  try {
    port_->Write(bytes);
    port_->DrainWriteBuffer();
  } catch (const std::exception& e) {
    PortLost(e.what());
  }
}

void CyberGlove::Send(std::initializer_list<uint8_t> bytes) {
  SendBytes(std::vector<uint8_t>(bytes));
}

bool CyberGlove::ReadByte(uint8_t* byte, double deadline) {
  // Wait with poll(2) on the descriptor rather than in libserial: a hung-up
  // line (a USB adapter pulled out, a pseudo-terminal closed) shows as
  // POLLHUP at once, where libserial would wait out the timeout every time.
  const double left = deadline - HostSeconds();
  pollfd fd{port_->GetFileDescriptor(), POLLIN, 0};
  const int ms = left > 0.0 ? static_cast<int>(std::ceil(left * 1000.0)) : 0;
  const int ready = ::poll(&fd, 1, ms);
  if (ready < 0 && errno != EINTR) PortLost(std::strerror(errno));
  if (ready <= 0) return false;
  if (fd.revents & (POLLHUP | POLLERR | POLLNVAL)) PortLost("the line hung up");
  try {
    unsigned char c = 0;
    port_->ReadByte(c, 1);
    *byte = c;
    return true;
  } catch (const LibSerial::ReadTimeout&) {
    return false;
  } catch (const std::exception& e) {
    PortLost(e.what());
  }
}

void CyberGlove::Drain(int quiet_ms) {
  uint8_t byte = 0;
  const double give_up = HostSeconds() + 2.0;  // a unit that never stops
  while (HostSeconds() < give_up &&
         ReadByte(&byte, HostSeconds() + quiet_ms / 1000.0)) {
  }
}

std::vector<uint8_t> CyberGlove::ReadReply(const std::string& command,
                                           const std::vector<uint8_t>& echo,
                                           int value_bytes,
                                           const std::vector<uint8_t>& args) {
  const double deadline = HostSeconds() + options_.timeout_ms / 1000.0;
  std::vector<uint8_t> got;
  uint8_t byte = 0;
  auto timeout = [&]() -> GloveError {
    return GloveError(GloveError::Kind::kTimeout,
                      "no reply to '" + command + "' within " +
                          std::to_string(options_.timeout_ms) + " ms" +
                          (got.empty() ? "" : " (got '" + Printable(got) + "')"));
  };
  // The echo, skipping whatever came before it.
  size_t matched = 0;
  while (matched < echo.size()) {
    if (!ReadByte(&byte, deadline)) throw timeout();
    got.push_back(byte);
    if (byte == echo[matched]) {
      ++matched;
    } else {
      matched = byte == echo[0] ? 1 : 0;
    }
  }
  // What follows: value_bytes bytes and the terminator, or an error 'e' code
  // 0x00 instead (told apart by the 0x00 at its third byte, which no value
  // reply of another length has there).
  static const std::vector<uint8_t> kCrLf = {'\r', '\n'};
  auto ends_as = [](const std::vector<uint8_t>& tail,
                    const std::vector<uint8_t>& head) {
    if (tail.size() != head.size() && tail.size() != head.size() + 2) return false;
    if (!std::equal(head.begin(), head.end(), tail.begin())) return false;
    return tail.size() == head.size() ||
           std::equal(kCrLf.begin(), kCrLf.end(), tail.begin() + head.size());
  };
  std::vector<uint8_t> body;
  const size_t value = value_bytes < 0 ? 0 : static_cast<size_t>(value_bytes);
  const size_t longest = value + args.size() + kCrLf.size() + 1;
  while (true) {
    if (!ReadByte(&byte, deadline)) throw timeout();
    got.push_back(byte);
    body.push_back(byte);
    if (body.size() == 3 && body[0] == kErrorLead && body[2] == kTerminator) {
      const GloveError::Kind kind = body[1] == kErrorGloveUnplugged
                                        ? GloveError::Kind::kUnplugged
                                        : GloveError::Kind::kErrorReply;
      throw GloveError(kind, "'" + command + "': " + DescribeError(body[1]));
    }
    if (byte != kTerminator) {
      if (value_bytes >= 0 && body.size() >= longest) break;
      continue;
    }
    if (value_bytes < 0) {
      body.pop_back();
      return body;
    }
    if (body.size() <= value) continue;  // a value byte of 0
    const std::vector<uint8_t> tail(body.begin() + value, body.end() - 1);
    if (ends_as(tail, {}) || (!args.empty() && ends_as(tail, args))) {
      body.resize(value);
      return body;
    }
    // The argument bytes echoed may hold a 0 themselves: read on while what
    // came is the start of their echo.
    if (tail.size() < args.size() &&
        std::equal(tail.begin(), tail.end(), args.begin())) {
      continue;
    }
    break;
  }
  throw GloveError(GloveError::Kind::kProtocol, "garbled reply to '" +
                                                    command + "': '" +
                                                    Printable(got) + "'");
}

int CyberGlove::QuerySensors() {
  Send({'?', 'S'});
  const int n = ReadReply("?S", {'?', 'S'}, 1)[0];
  if (n != 18 && n != 22) {
    throw GloveError(GloveError::Kind::kProtocol,
                     "the unit reports " + std::to_string(n) +
                         " sensors (a CyberGlove has 18 or 22)");
  }
  return n;
}

int CyberGlove::QueryGloveStatus() {
  Send({'?', 'G'});
  return ReadReply("?G", {'?', 'G'}, 1)[0];
}

bool CyberGlove::QueryRightHanded() {
  Send({'?', 'R'});
  return ReadReply("?R", {'?', 'R'}, 1)[0] != 0;
}

std::string CyberGlove::QueryInfo() {
  Send({'?', 'i'});
  std::string text;
  for (uint8_t c : ReadReply("?i", {'?', 'i'}, -1)) text += static_cast<char>(c);
  while (!text.empty() && (text.back() == '\r' || text.back() == '\n')) {
    text.pop_back();
  }
  return text;
}

void CyberGlove::SetSampleRate(double hz) {
  int w1 = 0, w2 = 0;
  PeriodWords(hz, &w1, &w2);
  SetSamplePeriod(w1, w2);
}

void CyberGlove::SetSamplePeriod(int w1, int w2) {
  if (w1 < 0 || w1 > 65535 || w2 < 0 || w2 > 65535) {
    throw std::invalid_argument("sample period words must be 0..65535");
  }
  const std::vector<uint8_t> args = {
      static_cast<uint8_t>(w1 >> 8), static_cast<uint8_t>(w1 & 0xff),
      static_cast<uint8_t>(w2 >> 8), static_cast<uint8_t>(w2 & 0xff)};
  std::vector<uint8_t> command = {'T'};
  command.insert(command.end(), args.begin(), args.end());
  SendBytes(command);
  ReadReply("T", {'T'}, 0, args);
}

void CyberGlove::SetFlag(uint8_t command, bool on) {
  const uint8_t v = on ? 1 : 0;
  Send({command, v});
  ReadReply(std::string(1, static_cast<char>(command)), {command}, 0, {v});
}

void CyberGlove::SetFilter(bool on) { SetFlag('F', on); }

void CyberGlove::SetStatusByte(bool on) {
  SetFlag('U', on);
  RecordFormat f = parser_.format();
  f.status = on;
  parser_.set_format(f);
}

void CyberGlove::SetTimestamp(bool on) {
  SetFlag('D', on);
  RecordFormat f = parser_.format();
  f.timestamp = on;
  parser_.set_format(f);
}

void CyberGlove::Restart() {
  Send({kCtrlR});
  streaming_ = false;
  const int saved = options_.timeout_ms;
  options_.timeout_ms = saved + static_cast<int>(kRestartSeconds * 1000.0);
  try {
    // The echo, then (when the unit is ready) "\r\n" and 0x00.
    ReadReply("^R", {kCtrlR}, -1);
  } catch (...) {
    options_.timeout_ms = saved;
    throw;
  }
  options_.timeout_ms = saved;
  RecordFormat f = parser_.format();
  f.timestamp = false;
  f.status = false;
  parser_ = RecordParser('S', f);
}

Sample CyberGlove::ToSample(const Record& record) {
  if (record.error != 0) {
    const GloveError::Kind kind = record.error == kErrorGloveUnplugged
                                      ? GloveError::Kind::kUnplugged
                                      : GloveError::Kind::kErrorReply;
    throw GloveError(kind, "'" + std::string(1, static_cast<char>(record.lead)) +
                               "': " + DescribeError(record.error));
  }
  Sample s;
  s.raw = record.raw;
  s.ticks = record.ticks;
  s.timestamp = record.ticks * kTickSeconds;
  s.status = record.status;
  s.host_time = HostSeconds();
  return s;
}

Sample CyberGlove::Poll() {
  if (streaming_) StopStreaming();
  Send({'G'});
  // The record after the echo, up to its terminator: no byte of a record is 0.
  std::vector<uint8_t> bytes = {'G'};
  const std::vector<uint8_t> body = ReadReply("G", {'G'}, -1);
  bytes.insert(bytes.end(), body.begin(), body.end());
  RecordFormat f = parser_.format();
  Record record;
  RecordKind kind = DecodeRecord(bytes.data(), bytes.size(), f, &record);
  const int extra = static_cast<int>(bytes.size()) + 1 - f.base_size();
  if (kind == RecordKind::kWrongLength && extra >= 0 && extra <= kMaxExtraBytes) {
    // A unit that adds bytes after the status byte (or no longer does).
    f.extra = extra;
    kind = DecodeRecord(bytes.data(), bytes.size(), f, &record);
    parser_.set_extra(extra);
  }
  if (kind == RecordKind::kWrongLength) {
    throw GloveError(GloveError::Kind::kProtocol,
                     "garbled reply to 'G': " + std::to_string(bytes.size() + 1) +
                         " bytes where a record has " + std::to_string(f.size()) +
                         " ('" + Printable(bytes) + "')");
  }
  return ToSample(record);
}

void CyberGlove::StartStreaming() {
  if (streaming_) return;
  parser_.Reset();
  Send({'S'});
  streaming_ = true;
}

CyberGlove::Read CyberGlove::ReadStreamed(Sample* sample, uint8_t* error,
                                          int timeout_ms) {
  const double deadline = HostSeconds() + timeout_ms / 1000.0;
  Record record;
  std::vector<uint8_t> buffer;
  while (!parser_.Next(&record)) {
    uint8_t byte = 0;
    if (!ReadByte(&byte, deadline)) return Read::kTimeout;
    parser_.Feed(&byte, 1);
    int available = 0;
    try {
      available = port_->GetNumberOfBytesAvailable();
    } catch (const std::exception& e) {
      PortLost(e.what());
    }
    if (available > 0) {
      buffer.clear();
      try {
        port_->Read(buffer, static_cast<size_t>(available), 1);
      } catch (const LibSerial::ReadTimeout&) {
        // What did arrive is in the buffer.
      } catch (const std::exception& e) {
        PortLost(e.what());
      }
      parser_.Feed(buffer.data(), buffer.size());
    }
  }
  if (record.error != 0) {
    *error = record.error;
    sample->raw = std::move(record.raw);
    sample->host_time = HostSeconds();
    return Read::kError;
  }
  *sample = ToSample(record);
  return Read::kSample;
}

void CyberGlove::StopStreaming() {
  if (!streaming_) return;
  streaming_ = false;
  Send({kCtrlC});
  // The records on the way, then the unit's 0x03 0x00; a unit that does not
  // answer Ctrl-C is stopped once the line is quiet.
  Drain(30);
  parser_.Reset();
}

}  // namespace glove
}  // namespace dag
