#include "magpie/runtime/domain.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <set>
#include <string>

#include <gtest/gtest.h>

namespace magpie::runtime {
namespace {

std::string LockFile(int domain) {
  return (std::filesystem::temp_directory_path() /
          ("magpie_dds_domain_" + std::to_string(domain) + ".lock"))
      .string();
}

TEST(ReserveLocalDomain, SameKeySameIdDistinctKeysDistinctIdsInRange) {
  std::string error;
  const int a = ReserveLocalDomain(40, &error);
  ASSERT_GE(a, kFirstReservedDomain) << error;
  EXPECT_LE(a, kLastReservedDomain);
  EXPECT_EQ(ReserveLocalDomain(40), a);
  std::set<int> ids{a};
  for (int key = 41; key < 45; ++key) {
    const int d = ReserveLocalDomain(key, &error);
    ASSERT_GE(d, 0) << error;
    EXPECT_TRUE(ids.insert(d).second) << "key " << key << " got " << d << " again";
  }
}

TEST(ReserveLocalDomain, TheLockIsHeldSoAnotherProcessCannotTakeIt) {
  const int d = ReserveLocalDomain(50);
  ASSERT_GE(d, 0);
  // flock conflicts between open file descriptions, as between processes.
  const int fd = ::open(LockFile(d).c_str(), O_RDWR | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  EXPECT_NE(::flock(fd, LOCK_EX | LOCK_NB), 0);
  ::close(fd);
  // A domain whose lock somebody else holds is skipped: hold the next free one's lock here
  // (as another process would), then reserve a new key.
  int other = -1;
  int other_fd = -1;
  for (int id = kFirstReservedDomain; id <= kLastReservedDomain && other < 0; ++id) {
    const int f = ::open(LockFile(id).c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (f >= 0 && ::flock(f, LOCK_EX | LOCK_NB) == 0) {
      other = id;
      other_fd = f;
    } else if (f >= 0) {
      ::close(f);
    }
  }
  ASSERT_GE(other, 0);
  for (int key = 51; key < 60; ++key) EXPECT_NE(ReserveLocalDomain(key), other);
  ::close(other_fd);
}

}  // namespace
}  // namespace magpie::runtime
