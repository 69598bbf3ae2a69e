#include "serial_port.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace magpie::gripper_mcu {
namespace {

constexpr std::pair<long, speed_t> kBauds[] = {
    {9600, B9600},       {19200, B19200},     {38400, B38400},     {57600, B57600},
    {115200, B115200},   {230400, B230400},   {460800, B460800},   {500000, B500000},
    {576000, B576000},   {921600, B921600},   {1000000, B1000000}, {1152000, B1152000},
    {1500000, B1500000}, {2000000, B2000000}, {3000000, B3000000},
};

bool ToSpeed(long baud, speed_t* speed) {
  for (const auto& [b, s] : kBauds) {
    if (b == baud) {
      *speed = s;
      return true;
    }
  }
  return false;
}

}  // namespace

bool IsSupportedBaud(long baud) {
  speed_t s;
  return ToSpeed(baud, &s);
}

std::string SupportedBauds() {
  std::string s;
  for (const auto& [b, speed] : kBauds) {
    (void)speed;
    s += (s.empty() ? "" : ", ") + std::to_string(b);
  }
  return s;
}

int OpenSerialPort(const std::string& path, long baud, std::string* error) {
  auto fail = [&](const std::string& what, int err) {
    *error = "device '" + path + "': " + what + ": " + std::strerror(err);
    return -1;
  };
  speed_t speed;
  if (!ToSpeed(baud, &speed)) {
    *error = "baud: expected one of " + SupportedBauds() + ", got " + std::to_string(baud);
    return -1;
  }
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return fail("cannot open", errno);
  termios t{};
  if (::tcgetattr(fd, &t) != 0) {
    const int err = errno;
    ::close(fd);
    return fail("not a serial device (tcgetattr)", err);
  }
  if (::ioctl(fd, TIOCEXCL) != 0) {
    const int err = errno;
    ::close(fd);
    return fail("cannot get exclusive access (TIOCEXCL)", err);
  }
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  t.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  if (::cfsetispeed(&t, speed) != 0 || ::cfsetospeed(&t, speed) != 0 ||
      ::tcsetattr(fd, TCSANOW, &t) != 0) {
    const int err = errno;
    ::close(fd);
    return fail("cannot set raw mode at " + std::to_string(baud) + " Bd (tcsetattr)", err);
  }
  // Whatever the line held before we opened it is stale.
  ::tcflush(fd, TCIOFLUSH);
  return fd;
}

}  // namespace magpie::gripper_mcu
