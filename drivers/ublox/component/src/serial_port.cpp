#include "magpie/ublox/serial_port.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace magpie::ublox {
namespace {

struct Baud {
  int64_t rate;
  speed_t speed;
};
constexpr Baud kBauds[] = {{4800, B4800},     {9600, B9600},     {19200, B19200},
                           {38400, B38400},   {57600, B57600},   {115200, B115200},
                           {230400, B230400}, {460800, B460800}, {921600, B921600}};

std::string Errno() { return std::strerror(errno); }

}  // namespace

bool BaudSupported(int64_t baud) {
  for (const Baud& b : kBauds) {
    if (b.rate == baud) return true;
  }
  return false;
}

const char* SupportedBauds() {
  return "4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800 or 921600";
}

bool SerialPort::Open(const std::string& device, int64_t baud, std::string* error) {
  Close();
  device_ = device;
  speed_t speed = 0;
  for (const Baud& b : kBauds) {
    if (b.rate == baud) speed = b.speed;
  }
  if (speed == 0) {
    *error = "baud rate " + std::to_string(baud) + " Bd, expected " + SupportedBauds();
    return false;
  }
  const int fd = ::open(device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    *error = "cannot open device '" + device + "': " + Errno();
    return false;
  }
  termios t{};
  if (::tcgetattr(fd, &t) != 0) {
    *error = "device '" + device + "' is not a serial port: " + Errno();
    ::close(fd);
    return false;
  }
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB | PARENB);
  t.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  ::cfsetispeed(&t, speed);
  ::cfsetospeed(&t, speed);
  if (::tcsetattr(fd, TCSANOW, &t) != 0) {
    *error = "cannot set raw mode at " + std::to_string(baud) + " Bd on '" + device + "': " + Errno();
    ::close(fd);
    return false;
  }
  // A second driver on the same port would steal bytes from this one: refuse it.
  ::ioctl(fd, TIOCEXCL);
  fd_ = fd;
  return true;
}

void SerialPort::Close() {
  if (fd_ >= 0) {
    ::ioctl(fd_, TIOCNXCL);
    ::close(fd_);
    fd_ = -1;
  }
}

void SerialPort::FlushInput() {
  if (fd_ >= 0) ::tcflush(fd_, TCIFLUSH);
}

bool SerialPort::WriteAll(const uint8_t* data, size_t n, int timeout_ms, std::string* error) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(fd_, data + done, n - done);
    if (w > 0) {
      done += static_cast<size_t>(w);
      continue;
    }
    if (w < 0 && errno != EAGAIN && errno != EINTR) {
      *error = "write to '" + device_ + "' failed: " + Errno();
      return false;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      *error = "write to '" + device_ + "' timed out after " + std::to_string(timeout_ms) + " ms";
      return false;
    }
    pollfd p{fd_, POLLOUT, 0};
    ::poll(&p, 1, static_cast<int>(left.count()));
  }
  return true;
}

SerialPort::ReadResult SerialPort::Read(uint8_t* data, size_t capacity, size_t* n, int timeout_ms,
                                        int wake_fd, std::string* error) {
  *n = 0;
  pollfd p[2] = {{fd_, POLLIN, 0}, {wake_fd, POLLIN, 0}};
  const int count = wake_fd >= 0 ? 2 : 1;
  const int r = ::poll(p, static_cast<nfds_t>(count), timeout_ms);
  if (r < 0) {
    if (errno == EINTR) return ReadResult::kTimeout;
    *error = "poll on '" + device_ + "' failed: " + Errno();
    return ReadResult::kError;
  }
  if (count == 2 && (p[1].revents & POLLIN) != 0) return ReadResult::kWoken;
  if (r == 0) return ReadResult::kTimeout;
  if ((p[0].revents & POLLIN) != 0) {
    const ssize_t got = ::read(fd_, data, capacity);
    if (got > 0) {
      *n = static_cast<size_t>(got);
      return ReadResult::kData;
    }
    if (got < 0 && (errno == EAGAIN || errno == EINTR)) return ReadResult::kTimeout;
    *error = got == 0 ? "device '" + device_ + "' closed (end of file)"
                      : "read from '" + device_ + "' failed: " + Errno();
    return ReadResult::kError;
  }
  if ((p[0].revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
    *error = "device '" + device_ + "' hung up (unplugged?)";
    return ReadResult::kError;
  }
  return ReadResult::kTimeout;
}

}  // namespace magpie::ublox
