// The connection layer of dem-server: cpp-httplib parses and routes the requests,
// this class owns each accepted connection (it overrides httplib's per-socket loop,
// as httplib's own SSLServer does) for what a server shared by a lab needs:
//
// - HTTPS (OpenSSL) with a PEM certificate chain and key (--tls-cert, --tls-key),
//   TLS 1.2 or newer; a plain HTTP request to it gets a 400 saying "use https://".
// - Bounds on what one client can hold: a request's head (request line and headers)
//   must arrive within head_timeout seconds of its first byte and be at most
//   max_head_bytes long (else 408 or 431, and the connection is closed), a body
//   within body_timeout seconds of the head, a TLS handshake within head_timeout;
//   every single read or write waits at most io_timeout, an idle kept-alive
//   connection at most httplib's keep-alive timeout. So a client sending its header
//   a byte at a time holds a worker thread for seconds, not for as long as it likes
//   (httplib alone restarts its read timeout at every byte and reads header lines of
//   any number and length).
#pragma once

#include <httplib.h>

#include <cstddef>
#include <string>

namespace tube::server {

struct ConnectionLimits {
  double head_timeout = 10;            // s from a request's first byte to the end of its head
  std::size_t max_head_bytes = 32768;  // request line + headers, bytes
  double body_timeout = 120;           // s for a request body, from the end of the head
  double io_timeout = 30;              // s one read or write may wait for the peer
};

class GuardedServer : public httplib::Server {
 public:
  explicit GuardedServer(ConnectionLimits limits);
  ~GuardedServer() override;

  // Serves HTTPS from now on with this certificate chain and private key (PEM files).
  // Throws std::runtime_error naming the file and OpenSSL's reason.
  void use_tls(const std::string& cert_file, const std::string& key_file);
  bool tls() const { return ctx_ != nullptr; }

  // On the thread handling a request: 408 when the request's head or body did not
  // arrive in time, 431 when its head was too long, else 0 (for the error handler,
  // which turns httplib's 400 into these, and for the body reader).
  static int request_cut_status();

 private:
  bool process_and_close_socket(socket_t sock) override;

  ConnectionLimits limits_;
  SSL_CTX* ctx_ = nullptr;
};

}  // namespace tube::server
