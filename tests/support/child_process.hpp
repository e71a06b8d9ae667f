#pragma once
// Programs as child processes, for the process tests: spawned with stdin from /dev/null and
// stdout and stderr into files, waited for with a timeout (a hang is killed and reported as -1),
// and a wait until a TCP port on 127.0.0.1 accepts connections. Test code: a failed spawn is a
// failed REQUIRE.
#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace cr10::test {

using ProcessClock = std::chrono::steady_clock;

//! A child process with stdout and stderr in files.
struct Child {
  pid_t pid = -1;
  std::string out_path;
  std::string err_path;
  ProcessClock::time_point started;  //!< just before the spawn
};

//! Spawns args[0] (a path, not searched) with args; stdout to out_path, stderr to err_path.
inline Child spawn_child(const std::vector<std::string>& args, const std::string& out_path,
                         const std::string& err_path) {
  Child c;
  c.out_path = out_path;
  c.err_path = err_path;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, c.out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, c.err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (const std::string& a : args) {
    argv.push_back(const_cast<char*>(a.c_str()));
  }
  argv.push_back(nullptr);
  c.started = ProcessClock::now();
  const int rc = posix_spawn(&c.pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  REQUIRE(rc == 0);
  return c;
}

//! As above, with stdout and stderr in tag.out and tag.err.
inline Child spawn_child(const std::vector<std::string>& args, const std::string& tag) {
  return spawn_child(args, tag + ".out", tag + ".err");
}

//! Waits up to timeout_s for the child: its wait status, or -1 after killing it (a hang).
inline int wait_child(Child& c, double timeout_s) {
  const auto deadline = ProcessClock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (ProcessClock::now() < deadline) {
    if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
      c.pid = -1;
      return status;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill(c.pid, SIGKILL);
  waitpid(c.pid, &status, 0);
  c.pid = -1;
  return -1;
}

//! True once a TCP connection to 127.0.0.1:port succeeds, false after timeout_s.
inline bool wait_listening(int port, double timeout_s) {
  const auto deadline = ProcessClock::now() + std::chrono::duration<double>(timeout_s);
  while (ProcessClock::now() < deadline) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd >= 0) {
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_port = htons(static_cast<std::uint16_t>(port));
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      const bool ok = connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
      close(fd);
      if (ok) {
        return true;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

}  // namespace cr10::test
