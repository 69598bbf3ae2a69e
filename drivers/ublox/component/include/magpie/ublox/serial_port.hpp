// A serial device in raw mode (termios): 8N1, no flow control, no line discipline, exclusive.
// Works for UART ttys, USB CDC-ACM (/dev/ttyACM*, where the baud rate is ignored) and ptys.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace magpie::ublox {

// Baud rates a u-blox receiver's UART takes.
bool BaudSupported(int64_t baud);
const char* SupportedBauds();  // "4800, 9600, ..., 921600"

class SerialPort {
 public:
  enum class ReadResult { kData, kTimeout, kWoken, kError };

  SerialPort() = default;
  ~SerialPort() { Close(); }
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  // False with `error` naming the device and the reason.
  bool Open(const std::string& device, int64_t baud, std::string* error);
  void Close();
  bool is_open() const { return fd_ >= 0; }
  const std::string& device() const { return device_; }

  // Drops what the kernel received and nobody has read yet.
  void FlushInput();
  // Writes all `n` bytes within `timeout_ms`; false with `error`.
  bool WriteAll(const uint8_t* data, size_t n, int timeout_ms, std::string* error);
  // Waits up to `timeout_ms` for data, then reads up to `capacity` bytes into `data` (*n).
  // kWoken: `wake_fd` (>= 0) became readable first. kError: the device failed or hung up.
  ReadResult Read(uint8_t* data, size_t capacity, size_t* n, int timeout_ms, int wake_fd,
                  std::string* error);

 private:
  int fd_ = -1;
  std::string device_;
};

}  // namespace magpie::ublox
