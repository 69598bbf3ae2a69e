// Local DDS domain reservation: a domain id that no other process on this machine that also
// reserves holds, for runs that must not hear anybody else (the in-process mission, tests).
//
// Two processes on one DDS domain on the same machine discover each other, and processes that
// both simulate `mav1` then exchange samples on the same topic names: a simulated run stops
// being deterministic. Ids derived from the process id (the old scheme) collide about once in a
// hundred pairs of concurrent processes; this reservation cannot collide. It holds an exclusive
// flock(2) on <temp dir>/magpie_dds_domain_<id>.lock for the life of the process (the kernel
// drops it when the process ends, however it ends).
#pragma once

#include <string>

namespace magpie::runtime {

// First and last id handed out: away from the team's domain 42 and below ROS 2's 232 limit.
inline constexpr int kFirstReservedDomain = 100;
inline constexpr int kLastReservedDomain = 232;

// The domain reserved for `key` in this process (the same id for the same key on every call;
// distinct keys get distinct ids). The search starts at a process-id-dependent id so concurrent
// processes rarely contend for a lock. Returns -1 and sets *error when every id is held or the
// lock files cannot be created.
int ReserveLocalDomain(int key = 0, std::string* error = nullptr);

}  // namespace magpie::runtime
