#include "magpie/runtime/domain.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>

namespace magpie::runtime {

int ReserveLocalDomain(int key, std::string* error) {
  static std::mutex mutex;
  static std::map<int, int> reserved;  // key -> domain; the lock fds stay open until exit
  std::lock_guard<std::mutex> lock(mutex);
  auto it = reserved.find(key);
  if (it != reserved.end()) return it->second;
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::temp_directory_path(ec);
  if (ec) {
    if (error) *error = "ReserveLocalDomain: no temporary directory: " + ec.message();
    return -1;
  }
  const int n = kLastReservedDomain - kFirstReservedDomain + 1;
  const int start = static_cast<int>((static_cast<unsigned>(getpid()) * 7u) % n);
  std::string last_error;
  for (int i = 0; i < n; ++i) {
    const int domain = kFirstReservedDomain + (start + i) % n;
    bool mine = false;
    for (const auto& [k, d] : reserved) mine = mine || d == domain;
    if (mine) continue;
    const std::string path =
        (dir / ("magpie_dds_domain_" + std::to_string(domain) + ".lock")).string();
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) {
      last_error = path + ": " + std::strerror(errno);
      continue;
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd);
      continue;
    }
    reserved[key] = domain;  // fd deliberately kept open: the lock lasts as long as the process
    return domain;
  }
  if (error) {
    *error = "ReserveLocalDomain: every DDS domain " + std::to_string(kFirstReservedDomain) + ".." +
             std::to_string(kLastReservedDomain) + " is held by another process" +
             (last_error.empty() ? "" : " (last error: " + last_error + ")");
  }
  return -1;
}

}  // namespace magpie::runtime
