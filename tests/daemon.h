#pragma once
// Starts the real showroomd binary on a free loopback port and stops it again.
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace showroom::test {

class Daemon {
 public:
  // nofile > 0: the daemon runs under that RLIMIT_NOFILE (ulimit -n).
  // validation: the Khronos layer on (the tests); off for benchmarks.
  // stderr_file: the daemon's stderr goes there (its log lines), not to the test's.
  // binary: another showroomd to run (a benchmark's old build); empty, this build's.
  explicit Daemon(std::vector<std::string> extra = {}, int nofile = 0, bool validation = true, std::string stderr_file = "",
                  std::string binary = "") {
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe");
    pid_ = fork();
    if (pid_ == 0) {
      if (nofile > 0) {
        rlimit r{rlim_t(nofile), rlim_t(nofile)};
        setrlimit(RLIMIT_NOFILE, &r);
      }
      if (!validation) unsetenv("SHOWROOM_VALIDATION");
      dup2(out[1], 1);
      close(out[0]);
      if (!stderr_file.empty()) {
        int fd = open(stderr_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) dup2(fd, 2);
      }
      std::vector<std::string> args{binary.empty() ? std::string(SHOWROOMD_PATH) : binary, "--port", "0"};
      if (validation) args.push_back("--validation");
      args.insert(args.end(), extra.begin(), extra.end());
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(out[1]);
    FILE* f = fdopen(out[0], "r");
    char line[512];
    // "showroomd listening on http://127.0.0.1:PORT"
    while (std::fgets(line, sizeof line, f)) {
      std::string s(line);
      auto at = s.rfind(':');
      if (s.find("listening on") != std::string::npos && at != std::string::npos) {
        port_ = uint16_t(std::stoi(s.substr(at + 1)));
        break;
      }
    }
    out_ = f;
    if (!port_) throw std::runtime_error("showroomd did not start");
  }
  ~Daemon() {
    stop();
    if (out_) fclose(out_);
  }
  // SIGTERM and wait; the exit status as waitpid gives it (0: a clean exit).
  int stop() {
    if (pid_ <= 0) return status_;
    kill(pid_, SIGTERM);
    waitpid(pid_, &status_, 0);
    pid_ = -1;
    return status_;
  }
  uint16_t port() const { return port_; }
  pid_t pid() const { return pid_; }
  // The daemon's CPU time so far (user + system), in clock ticks.
  long cpu_ticks() const {
    FILE* f = std::fopen(("/proc/" + std::to_string(pid_) + "/stat").c_str(), "r");
    if (!f) return -1;
    char buf[2048];
    size_t n = std::fread(buf, 1, sizeof buf - 1, f);
    std::fclose(f);
    buf[n] = 0;
    std::string s(buf);
    auto close = s.rfind(')');  // fields after the command name: state is field 3, utime 14, stime 15
    long utime = 0, stime = 0;
    std::sscanf(s.c_str() + close + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %ld %ld", &utime, &stime);
    return utime + stime;
  }
  // Resident memory, KiB.
  long rss_kb() const {
    FILE* f = std::fopen(("/proc/" + std::to_string(pid_) + "/status").c_str(), "r");
    if (!f) return -1;
    char line[256];
    long kb = -1;
    while (std::fgets(line, sizeof line, f))
      if (std::sscanf(line, "VmRSS: %ld kB", &kb) == 1) break;
    std::fclose(f);
    return kb;
  }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  uint16_t port_ = 0;
  FILE* out_ = nullptr;
};

}  // namespace showroom::test
