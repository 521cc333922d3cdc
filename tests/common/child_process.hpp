// A child process for the tests and benchmarks (tests/agent/agent_harness.hpp,
// tests/server/server_harness.hpp): fork/exec with stdout and stderr to a log file, stopped by
// PID on every exit path of a test. The child gets SIGKILL from the kernel when the thread
// that started it dies (PR_SET_PDEATHSIG), so even a crashed test leaves nothing behind. It
// inherits no descriptor of the test's but stdin and its log on 1 and 2.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace swarm::testproc {

struct ChildOptions {
  bool append_log = false;  ///< append to the log (a restarted server keeps one log) instead of truncating
  double stop_grace_s = 0;  ///< destructor: SIGTERM and this long before SIGKILL; 0: SIGKILL at once
};

class Child {
 public:
  Child() = default;
  Child(const std::vector<std::string>& argv, const std::string& log_path, ChildOptions o = {}) {
    Start(argv, log_path, o);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  Child(Child&& o) noexcept
      : pid_(o.pid_), status_(o.status_), exited_(o.exited_), log_(std::move(o.log_)), opt_(o.opt_) {
    o.pid_ = -1;
  }
  ~Child() {
    if (pid_ > 0 && Running()) Stop(opt_.stop_grace_s);
  }

  void Start(const std::vector<std::string>& argv, const std::string& log_path, ChildOptions o = {}) {
    log_ = log_path;
    opt_ = o;
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const int flags = O_WRONLY | O_CREAT | (o.append_log ? O_APPEND : O_TRUNC);
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) throw std::runtime_error("fork failed for " + argv[0]);
    if (pid == 0) {
      // Child: only async-signal-safe calls until exec.
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);
      const int fd = open(log_path.c_str(), flags, 0644);
      if (fd >= 0) {
        dup2(fd, 1);
        dup2(fd, 2);
        close(fd);
      }
      // Nothing else of the test's: its own DDS participant's sockets and shared-memory
      // locks would otherwise live on in every agent or server it starts after it.
      close_range(3, ~0U, 0);
      execve(args[0], args.data(), environ);
      _exit(127);
    }
    pid_ = pid;
    exited_ = false;
  }

  [[nodiscard]] int pid() const { return pid_; }
  [[nodiscard]] const std::string& log() const { return log_; }

  bool Running() {
    if (pid_ <= 0 || exited_) return false;
    int st = 0;
    const pid_t r = waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      exited_ = true;
      status_ = st;
      return false;
    }
    return r == 0;
  }

  void Signal(int sig) {
    if (Running()) ::kill(pid_, sig);
  }

  /// Waits for the exit; returns the exit code (128 + signal if killed), or -1 on timeout.
  int Wait(double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (Running()) {
      if (std::chrono::steady_clock::now() > until) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (!exited_) return -1;
    if (WIFEXITED(status_)) return WEXITSTATUS(status_);
    if (WIFSIGNALED(status_)) return 128 + WTERMSIG(status_);
    return -1;
  }

  /// SIGTERM, then SIGKILL after timeout_s (at once if 0); returns the exit code.
  int Stop(double timeout_s) {
    if (!Running()) return Wait(0.0);
    int rc = -1;
    if (timeout_s > 0) {
      Signal(SIGTERM);
      rc = Wait(timeout_s);
    }
    if (rc < 0) {
      Signal(SIGKILL);
      rc = Wait(5.0);
    }
    return rc;
  }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  bool exited_ = false;
  std::string log_;
  ChildOptions opt_;
};

}  // namespace swarm::testproc
