// A serial device opened raw (termios), for the gripper MCU driver.
#pragma once

#include <string>

namespace magpie::gripper_mcu {

// Whether `baud` is a rate termios can set (B9600 ... B3000000).
bool IsSupportedBaud(long baud);
// "9600, 19200, ..., 3000000"
std::string SupportedBauds();

// Opens `path` as a raw serial port: 8 data bits, no parity, 1 stop bit, no flow control, no
// echo or line editing, non-blocking, close-on-exec, exclusive (TIOCEXCL: a second open by
// another process fails with EBUSY). Returns the file descriptor, or -1 with *error naming the
// device and what went wrong.
int OpenSerialPort(const std::string& path, long baud, std::string* error);

}  // namespace magpie::gripper_mcu
