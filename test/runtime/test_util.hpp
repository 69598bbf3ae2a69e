// Helpers shared by the runtime tests: temp files, child processes, DDS domains.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "magpie/runtime/domain.hpp"

namespace magpie::runtime::testing {

inline std::string SourceDir() { return MAGPIE_SOURCE_DIR; }
inline std::string BinaryDir() { return MAGPIE_BINARY_DIR; }
inline std::string QosFile() { return SourceDir() + "/bringup/qos_profiles.xml"; }
inline std::string PluginPath(const std::string& name) {
  return BinaryDir() + "/lib/lib" + name + ".so";
}

// A DDS domain no other concurrently running test uses (ctest -j runs binaries in parallel),
// one per offset: reserved for the life of this process (magpie/runtime/domain.hpp).
inline int UniqueDomain(int offset = 0) {
  std::string error;
  const int domain = runtime::ReserveLocalDomain(offset, &error);
  if (domain < 0) {
    std::fprintf(stderr, "%s\n", error.c_str());
    std::abort();
  }
  return domain;
}

// A fresh directory under the build tree, removed at destruction.
class TempDir {
 public:
  TempDir() {
    std::string templ = BinaryDir() + "/tmp_runtime_test_XXXXXX";
    std::filesystem::create_directories(BinaryDir());
    char* made = mkdtemp(templ.data());
    path_ = made ? made : "";
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string Write(const std::string& name, const std::string& text) const {
    const std::string p = path_ + "/" + name;
    std::ofstream(p) << text;
    return p;
  }

 private:
  std::string path_;
};

struct ProcessResult {
  int exit_code = -1;  // -1 if killed by a signal
  int signal = 0;
  std::string out;
  std::string err;
};

// Runs `args` (argv[0] a path) under `timeout -s KILL <seconds>` and waits for it; stdout and
// stderr captured through files.
inline ProcessResult RunProcess(const std::vector<std::string>& args, int timeout_s,
                                const TempDir& dir, const std::string& tag) {
  const std::string out_path = dir.path() + "/" + tag + ".out";
  const std::string err_path = dir.path() + "/" + tag + ".err";
  pid_t pid = fork();
  if (pid == 0) {
    std::freopen(out_path.c_str(), "w", stdout);
    std::freopen(err_path.c_str(), "w", stderr);
    std::vector<std::string> full = {"/usr/bin/timeout", "-s", "KILL",
                                     std::to_string(timeout_s)};
    full.insert(full.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : full) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  ProcessResult r;
  int status = 0;
  waitpid(pid, &status, 0);
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  r.out = slurp(out_path);
  r.err = slurp(err_path);
  return r;
}

}  // namespace magpie::runtime::testing
