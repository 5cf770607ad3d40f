#include "guarded_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace tube::server {

namespace {

using Clock = std::chrono::steady_clock;

Clock::time_point after(double seconds) {
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

std::string openssl_error() {
  std::string out;
  while (const unsigned long e = ERR_get_error()) {
    char buf[256];
    ERR_error_string_n(e, buf, sizeof buf);
    out += (out.empty() ? "" : "; ") + std::string(buf);
  }
  return out.empty() ? "unknown OpenSSL error" : out;
}

// Waits until `fd` has `events` (POLLIN / POLLOUT) or `until` passes. True when ready.
// False only once `until` has passed (or poll fails).
bool wait_for(int fd, short events, Clock::time_point until) {
  for (;;) {
    const auto now = Clock::now();
    if (now >= until) return false;
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(until - now).count();
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 1000)));
    if (r > 0) return true;  // readable, writable, or an error/hang-up that the next call reports
    if (r < 0 && errno != EINTR) return false;
  }
}

// One accepted connection as httplib's Stream: plain or TLS, non-blocking underneath,
// with the read deadline of the request phase it is in.
class Connection final : public httplib::Stream {
 public:
  Connection(int fd, SSL* ssl, const ConnectionLimits& limits) : fd_(fd), ssl_(ssl), limits_(limits) {}

  // A request's first byte is here: its head has head_timeout and max_head_bytes.
  void begin_request() {
    phase_ = Phase::head;
    head_bytes_ = 0;
    deadline_ = after(limits_.head_timeout);
    wrote_ = false;
  }
  // httplib has parsed the head: the body (if the handler reads one) has body_timeout.
  void head_done() {
    phase_ = Phase::body;
    deadline_ = after(limits_.body_timeout);
  }
  int cut() const { return cut_; }
  bool wrote() const { return wrote_; }
  bool buffered() const { return off_ < len_ || (ssl_ && SSL_pending(ssl_) > 0); }

  // Writes a whole response that httplib did not (the request line itself was cut).
  void write_all(const std::string& text) {
    for (std::size_t at = 0; at < text.size();) {
      const ssize_t n = write(text.data() + at, text.size() - at);
      if (n <= 0) return;
      at += static_cast<std::size_t>(n);
    }
  }

  bool is_readable() const override {
    return buffered() || wait_for(fd_, POLLIN, std::min(after(limits_.io_timeout), read_deadline()));
  }
  bool is_writable() const override { return wait_for(fd_, POLLOUT, after(limits_.io_timeout)); }

  ssize_t read(char* ptr, size_t size) override {
    if (cut_) return -1;
    if (off_ == len_) {
      const ssize_t got = fill();
      if (got <= 0) return got;
      off_ = 0;
      len_ = static_cast<std::size_t>(got);
    }
    const std::size_t n = std::min(size, len_ - off_);
    if (phase_ == Phase::head) {
      head_bytes_ += n;
      if (head_bytes_ > limits_.max_head_bytes) {
        cut_ = 431;
        return -1;
      }
    }
    std::memcpy(ptr, buf_ + off_, n);
    off_ += n;
    return static_cast<ssize_t>(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
    // No read deadline while the answer goes out (SSE streams last hours); an interim
    // "100 Continue" (curl sends Expect: 100-continue with bodies over 1 kB) is no
    // answer: the body's deadline still holds.
    static constexpr char kContinue[] = "HTTP/1.1 100 ";
    if (!(phase_ == Phase::body && size >= sizeof kContinue - 1 && std::memcmp(ptr, kContinue, sizeof kContinue - 1) == 0)) {
      phase_ = Phase::response;
      wrote_ = true;
    }
    const auto until = after(limits_.io_timeout);
    for (;;) {
      if (ssl_) {
        const int n = SSL_write(ssl_, ptr, static_cast<int>(std::min<size_t>(size, 1 << 30)));
        if (n > 0) return n;
        const int e = SSL_get_error(ssl_, n);
        if (!(e == SSL_ERROR_WANT_WRITE || e == SSL_ERROR_WANT_READ) ||
            !wait_for(fd_, e == SSL_ERROR_WANT_READ ? POLLIN : POLLOUT, until))
          return -1;
      } else {
        const ssize_t n = ::send(fd_, ptr, size, MSG_NOSIGNAL);
        if (n >= 0) return n;
        if (errno == EINTR) continue;
        if (errno != EAGAIN || !wait_for(fd_, POLLOUT, until)) return -1;
      }
    }
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (::getpeername(fd_, reinterpret_cast<sockaddr*>(&a), &len) == 0) describe(a, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) == 0) describe(a, ip, port);
  }
  socket_t socket() const override { return fd_; }

 private:
  enum class Phase { head, body, response };

  Clock::time_point read_deadline() const { return phase_ == Phase::response ? Clock::time_point::max() : deadline_; }

  // Reads what is there into buf_, waiting up to io_timeout and at most to the
  // phase's deadline (past which the request is cut with 408). 0 at the peer's end.
  ssize_t fill() {
    const auto io_until = after(limits_.io_timeout);
    for (;;) {
      short want = POLLIN;
      if (ssl_) {
        const int n = SSL_read(ssl_, buf_, sizeof buf_);
        if (n > 0) return n;
        const int e = SSL_get_error(ssl_, n);
        if (e == SSL_ERROR_ZERO_RETURN) return 0;
        if (e != SSL_ERROR_WANT_READ && e != SSL_ERROR_WANT_WRITE) return -1;
        if (e == SSL_ERROR_WANT_WRITE) want = POLLOUT;
      } else {
        const ssize_t n = ::recv(fd_, buf_, sizeof buf_, 0);
        if (n >= 0) return n;
        if (errno == EINTR) continue;
        if (errno != EAGAIN) return -1;
      }
      if (!wait_for(fd_, want, std::min(io_until, read_deadline()))) {
        // The head or body did not come in time (its deadline, or io_timeout of
        // silence): 408. While the answer goes out, a read that waits is no request.
        if (phase_ != Phase::response) cut_ = 408;
        return -1;
      }
    }
  }

  static void describe(const sockaddr_storage& a, std::string& ip, int& port) {
    char text[INET6_ADDRSTRLEN] = "";
    if (a.ss_family == AF_INET) {
      const auto& v4 = reinterpret_cast<const sockaddr_in&>(a);
      ::inet_ntop(AF_INET, &v4.sin_addr, text, sizeof text);
      port = ntohs(v4.sin_port);
    } else if (a.ss_family == AF_INET6) {
      const auto& v6 = reinterpret_cast<const sockaddr_in6&>(a);
      ::inet_ntop(AF_INET6, &v6.sin6_addr, text, sizeof text);
      port = ntohs(v6.sin6_port);
    }
    ip = text;
  }

  int fd_;
  SSL* ssl_;
  const ConnectionLimits& limits_;
  Phase phase_ = Phase::head;
  Clock::time_point deadline_ = Clock::time_point::max();
  std::size_t head_bytes_ = 0;
  int cut_ = 0;
  bool wrote_ = false;
  char buf_[16384];
  std::size_t off_ = 0, len_ = 0;
};

thread_local const Connection* t_current = nullptr;

// A short problem+json answer written by hand (httplib has not parsed a request).
std::string raw_problem(int status, const char* title, const std::string& detail) {
  const std::string body = "{\"type\":\"about:blank\",\"title\":\"" + std::string(title) + "\",\"status\":" +
                           std::to_string(status) + ",\"detail\":\"" + detail + "\"}";
  return "HTTP/1.1 " + std::to_string(status) + " " + title +
         "\r\nContent-Type: application/problem+json\r\nConnection: close\r\nContent-Length: " +
         std::to_string(body.size()) + "\r\n\r\n" + body;
}

}  // namespace

GuardedServer::GuardedServer(ConnectionLimits limits) : limits_(limits) {}

GuardedServer::~GuardedServer() {
  if (ctx_) SSL_CTX_free(ctx_);
}

int GuardedServer::request_cut_status() { return t_current ? t_current->cut() : 0; }

void GuardedServer::use_tls(const std::string& cert_file, const std::string& key_file) {
  SSL_CTX* ctx = SSL_CTX_new(TLS_server_method());
  if (!ctx) throw std::runtime_error("cannot set up TLS: " + openssl_error());
  auto fail = [&](const std::string& what) {
    const std::string why = openssl_error();
    SSL_CTX_free(ctx);
    throw std::runtime_error(what + ": " + why);
  };
  SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION);
  SSL_CTX_set_options(ctx, SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION | SSL_OP_CIPHER_SERVER_PREFERENCE);
  SSL_CTX_set_mode(ctx, SSL_MODE_ENABLE_PARTIAL_WRITE | SSL_MODE_ACCEPT_MOVING_WRITE_BUFFER);
  if (SSL_CTX_use_certificate_chain_file(ctx, cert_file.c_str()) != 1)
    fail("cannot use --tls-cert " + cert_file + " (a PEM certificate, then any intermediates)");
  if (SSL_CTX_use_PrivateKey_file(ctx, key_file.c_str(), SSL_FILETYPE_PEM) != 1)
    fail("cannot use --tls-key " + key_file + " (an unencrypted PEM private key)");
  if (SSL_CTX_check_private_key(ctx) != 1) fail("--tls-key " + key_file + " is not the key of --tls-cert " + cert_file);
  if (ctx_) SSL_CTX_free(ctx_);
  ctx_ = ctx;
}

bool GuardedServer::process_and_close_socket(socket_t sock) {
  ::fcntl(sock, F_SETFD, FD_CLOEXEC);
  ::fcntl(sock, F_SETFL, ::fcntl(sock, F_GETFL) | O_NONBLOCK);
  SSL* ssl = nullptr;
  auto close_all = [&] {
    if (ssl) {
      SSL_shutdown(ssl);  // one non-blocking try: a courtesy, not waited for
      SSL_free(ssl);
    }
    ::shutdown(sock, SHUT_RDWR);
    ::close(sock);
    return false;
  };
  // Waits for the next request's first byte (or buffered bytes) for the keep-alive
  // time, giving up early when the server stops.
  auto wait_request = [&](const Connection* c) {
    if (c && c->buffered()) return true;
    const auto until = after(static_cast<double>(keep_alive_timeout_sec_));
    while (svr_sock_ != INVALID_SOCKET) {
      const auto slice = std::min(until, after(0.2));
      if (wait_for(sock, POLLIN, slice)) return true;
      if (Clock::now() >= until) return false;
    }
    return false;
  };

  if (ctx_) {
    if (!wait_request(nullptr)) return close_all();
    // A TLS record starts with 0x16 (handshake); letters are someone speaking plain
    // HTTP to the HTTPS port: tell them, in plain HTTP.
    char first = 0;
    if (::recv(sock, &first, 1, MSG_PEEK) == 1 && first >= 'A' && first <= 'Z') {
      Connection plain(sock, nullptr, limits_);
      plain.write_all(raw_problem(400, "Bad Request",
                                  "this server speaks HTTPS only: use an https:// URL (curl --cacert CERT.pem "
                                  "https://...)"));
      return close_all();
    }
    ssl = SSL_new(ctx_);
    if (!ssl || SSL_set_fd(ssl, sock) != 1) return close_all();
    const auto until = after(limits_.head_timeout);
    for (;;) {
      const int r = SSL_accept(ssl);
      if (r == 1) break;
      const int e = SSL_get_error(ssl, r);
      if (!(e == SSL_ERROR_WANT_READ || e == SSL_ERROR_WANT_WRITE) ||
          !wait_for(sock, e == SSL_ERROR_WANT_READ ? POLLIN : POLLOUT, until)) {
        ERR_clear_error();
        SSL_free(ssl);
        ssl = nullptr;
        return close_all();
      }
    }
  }

  Connection conn(sock, ssl, limits_);
  bool ok = false;
  for (std::size_t left = keep_alive_max_count_; left > 0 && svr_sock_ != INVALID_SOCKET; --left) {
    if (!wait_request(&conn)) break;
    conn.begin_request();
    bool closed = false;
    t_current = &conn;
    ok = process_request(conn, left == 1, closed, [&](httplib::Request& req) {
      conn.head_done();
      req.ssl = ssl;
    });
    t_current = nullptr;
    if (conn.cut() && !conn.wrote()) {
      // Cut in the request line: httplib gave up without an answer.
      conn.write_all(conn.cut() == 408
                         ? raw_problem(408, "Request Timeout", "the request did not arrive in time")
                         : raw_problem(431, "Request Header Fields Too Large", "the request head is too long"));
    }
    if (!ok || closed || conn.cut()) break;
  }
  close_all();
  return ok;
}

}  // namespace tube::server
