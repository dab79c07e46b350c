#pragma once
// `sketch2mocap serve` as a child process on a free loopback port, for the server's
// tests (server_test.cc, server_limits_test.cc), and raw bytes on the wire.

#include <fcntl.h>
#include <httplib.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/test_util.h"

extern char** environ;

namespace s2m::testing {

// `serve DB --port 0 --backend cpu EXTRA...`, its output in a log file.
class ServerProcess {
 public:
  explicit ServerProcess(const std::filesystem::path& db, std::vector<std::string> extra = {});
  ~ServerProcess();
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int port() const { return port_; }  // -1 when it did not start
  pid_t pid() const { return pid_; }
  std::string log() const;
  // The server logs a request after answering it: wait up to 10 s for the line.
  bool wait_for_log(const std::regex& line) const;
  // SIGINT, as Ctrl-C sends it; the exit status, or -1 when it did not stop within 10 s.
  int interrupt();
  httplib::Client client() const;

 private:
  TempDir dir_;
  std::filesystem::path log_;
  pid_t pid_ = -1;
  int port_ = -1;
};

// Bytes on the wire exactly as given (no client normalises the path), answer as read.
std::string raw_request(int port, const std::string& request);
// A socket connected to 127.0.0.1:port (receives time out after `receive_timeout_s`, 0:
// never), or -1.
int connect_loopback(int port, int receive_timeout_s = 0);
// The status of a raw answer, -1 when there is none.
int status_of(const std::string& response);

// ---- definitions ----------------------------------------------------------------------

inline ServerProcess::ServerProcess(const std::filesystem::path& db, std::vector<std::string> extra) {
  log_ = dir_ / "serve.log";
  std::vector<std::string> args = {S2M_APP, "serve", db.string(), "--port", "0", "--backend", "cpu"};
  args.insert(args.end(), extra.begin(), extra.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  const int rc = posix_spawn(&pid_, S2M_APP, &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    pid_ = -1;
    return;
  }
  // The server prints its address once it listens.
  const std::regex address(R"(serving the sketch pad at http://127\.0\.0\.1:(\d+)/)");
  for (auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
       std::chrono::steady_clock::now() < deadline;) {
    std::smatch m;
    const std::string text = log();
    if (std::regex_search(text, m, address)) {
      port_ = std::stoi(m[1]);
      return;
    }
    int status;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

inline ServerProcess::~ServerProcess() {
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
}

inline std::string ServerProcess::log() const {
  std::ifstream in(log_, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline bool ServerProcess::wait_for_log(const std::regex& line) const {
  for (auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
       std::chrono::steady_clock::now() < deadline;) {
    if (std::regex_search(log(), line)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

inline int ServerProcess::interrupt() {
  if (pid_ <= 0) return -1;
  kill(pid_, SIGINT);
  for (auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
       std::chrono::steady_clock::now() < deadline;) {
    int status;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return -1;
}

inline httplib::Client ServerProcess::client() const {
  httplib::Client c("127.0.0.1", port_);
  c.set_connection_timeout(10);
  c.set_read_timeout(60);
  c.set_write_timeout(10);
  return c;
}

inline int connect_loopback(int port, int receive_timeout_s) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (receive_timeout_s > 0) {
    timeval tv{receive_timeout_s, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

inline std::string raw_request(int port, const std::string& request) {
  const int fd = connect_loopback(port, 10);
  std::string out;
  if (fd >= 0 && send(fd, request.data(), request.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(request.size())) {
    // Until the server closes or one whole answer (headers and Content-Length bytes) is in.
    char buf[4096];
    ssize_t n;
    while ((n = recv(fd, buf, sizeof buf, 0)) > 0) {
      out.append(buf, static_cast<size_t>(n));
      const size_t head = out.find("\r\n\r\n");
      if (head == std::string::npos) continue;
      std::smatch m;
      const std::string headers = out.substr(0, head);
      if (std::regex_search(headers, m, std::regex("Content-Length: (\\d+)", std::regex::icase)) &&
          out.size() >= head + 4 + std::stoul(m[1]))
        break;
    }
  }
  if (fd >= 0) close(fd);
  return out;
}

inline int status_of(const std::string& response) {
  return response.size() > 12 && response.rfind("HTTP/1.1 ", 0) == 0 ? std::stoi(response.substr(9, 3)) : -1;
}

}  // namespace s2m::testing
