// What one client may hold of a shared server (a real dem-server, raw sockets):
// - a client sending its request head a byte at a time is cut with 408 after
//   --header-timeout, so three of them do not hold a three-thread server;
// - a head longer than --max-header-bytes (many lines, each short) is a 431;
// - a body that stalls is a 408 after --body-timeout;
// - wrong tokens from one address are limited (--auth-failures a minute: then 429
//   with Retry-After, for that address only) and logged;
// - a non-loopback --host needs TLS (or --insecure-http);
// - --max-disk-per-user refuses new runs of a user whose runs' files fill it (507).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <poll.h>

#include <future>

#include "server_util.hpp"

using namespace tube::server_test;

namespace {

// A TCP connection to 127.0.0.1:port from `source` (any 127.x address).
int connect_to(int port, const char* source = "127.0.0.1") {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in from{};
  from.sin_family = AF_INET;
  ::inet_pton(AF_INET, source, &from.sin_addr);
  if (::bind(s, reinterpret_cast<sockaddr*>(&from), sizeof from) != 0) ADD_FAILURE() << "bind " << source;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) ADD_FAILURE() << "connect " << port;
  return s;
}

// Everything the server sends until it closes the connection (or `limit` passes).
std::string read_all(int s, std::chrono::seconds limit = 60s) {
  std::string out;
  const auto end = std::chrono::steady_clock::now() + limit;
  char buf[4096];
  while (std::chrono::steady_clock::now() < end) {
    pollfd p{s, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = ::recv(s, buf, sizeof buf, 0);
    if (n <= 0) break;
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

bool send_all(int s, const std::string& text) {
  return ::send(s, text.data(), text.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(text.size());
}

// A slowloris client: the request line, then one header byte every 100 ms, without
// end, until the server answers or `limit` passes. Returns what the server said and
// how long it took to say it.
std::pair<std::string, double> trickle(int port, std::chrono::seconds limit) {
  const int s = connect_to(port);
  const auto t0 = std::chrono::steady_clock::now();
  send_all(s, "GET /health HTTP/1.1\r\nHost: x\r\nX-Slow: ");
  std::string answer;
  while (std::chrono::steady_clock::now() - t0 < limit) {
    pollfd p{s, POLLIN, 0};
    if (::poll(&p, 1, 100) > 0) {
      answer = read_all(s, 5s);
      break;
    }
    if (!send_all(s, "a")) break;  // the server closed without a word
  }
  ::close(s);
  return {answer, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
}

std::string token_for(const fs::path& data, const std::string& name, const fs::path& tmp) {
  auto r = run_server_command({"token", "add", name, "--data", data.string()}, tmp);
  EXPECT_EQ(r.code, 0) << r.err;
  std::string t = r.out;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  return t;
}

}  // namespace

TEST(server_guard, SlowHeadersAreCutAndDoNotHoldTheWorkers) {
  TempDir dir;
  // Three threads for connections in all; three slow clients would hold every one.
  Server srv(dir.path() / "data", {"--header-timeout", "1", "--http-threads", "3", "--max-sse", "1"});
  std::vector<std::future<std::pair<std::string, double>>> slow;
  for (int k = 0; k < 3; ++k) slow.push_back(std::async(std::launch::async, trickle, srv.port(), 60s));
  std::this_thread::sleep_for(300ms);
  // A plain request gets its answer while they trickle (within the header timeout
  // and the keep-alive time, not after the trickles' 60 s).
  auto c = srv.client();
  c.set_read_timeout(40, 0);
  auto r = c.Get("/service-info");
  ASSERT_TRUE(r) << "no answer while slow clients held the workers";
  EXPECT_EQ(r->status, 200);
  for (auto& f : slow) {
    const auto [answer, took] = f.get();
    std::cout << "slow client cut after " << took << " s\n";
    EXPECT_EQ(answer.rfind("HTTP/1.1 408 Request Timeout\r\n", 0), 0u) << answer;
    EXPECT_NE(answer.find("application/problem+json"), std::string::npos) << answer;
    EXPECT_LT(took, 60) << "the slow client was never cut";
  }
}

TEST(server_guard, AnOverlongHeadIs431) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--max-header-bytes", "16384"});
  // Forty lines of 4 kB: each under httplib's own line limit, 160 kB in all.
  std::string head = "GET /health HTTP/1.1\r\nHost: x\r\n";
  for (int k = 0; k < 40; ++k) head += "X-Pad-" + std::to_string(k) + ": " + std::string(4000, 'a') + "\r\n";
  head += "\r\n";
  const int s = connect_to(srv.port());
  send_all(s, head);
  const std::string answer = read_all(s, 30s);
  ::close(s);
  EXPECT_EQ(answer.rfind("HTTP/1.1 431 Request Header Fields Too Large\r\n", 0), 0u) << answer.substr(0, 300);
  EXPECT_NE(answer.find("--max-header-bytes"), std::string::npos) << answer;
  // A request line alone over the limit is cut too.
  const int s2 = connect_to(srv.port());
  send_all(s2, "GET /" + std::string(20000, 'a'));
  const std::string answer2 = read_all(s2, 30s);
  ::close(s2);
  EXPECT_EQ(answer2.rfind("HTTP/1.1 431", 0), 0u) << answer2.substr(0, 300);
  EXPECT_EQ(srv.client().Get("/health")->status, 200);
}

TEST(server_guard, AStalledBodyIs408) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--body-timeout", "1"});
  const int s = connect_to(srv.port());
  send_all(s, "POST /runs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{\"kind\":");
  const auto t0 = std::chrono::steady_clock::now();
  const std::string answer = read_all(s, 60s);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ::close(s);
  EXPECT_EQ(answer.rfind("HTTP/1.1 408", 0), 0u) << answer.substr(0, 300);
  EXPECT_NE(answer.find("--body-timeout"), std::string::npos) << answer;
  EXPECT_LT(took, 30);  // httplib's own read timeout (30 s) would have answered 400 then
  // The same after an interim "100 Continue" (curl asks for one with bodies over 1 kB).
  const int s2 = connect_to(srv.port());
  send_all(s2, "POST /runs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 2000\r\n"
               "Expect: 100-continue\r\n\r\n");
  std::string interim;
  char ch = 0;
  while (interim.find("\r\n\r\n") == std::string::npos && ::recv(s2, &ch, 1, 0) == 1) interim += ch;
  EXPECT_EQ(interim.rfind("HTTP/1.1 100 Continue", 0), 0u) << interim;
  send_all(s2, "{\"kind\":");
  const auto t1 = std::chrono::steady_clock::now();
  const std::string answer2 = read_all(s2, 60s);
  const double took2 = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  ::close(s2);
  EXPECT_EQ(answer2.rfind("HTTP/1.1 408", 0), 0u) << answer2.substr(0, 300);
  EXPECT_LT(took2, 30);
}

TEST(server_guard, WrongTokensAreLimitedPerAddress) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const std::string alice = token_for(data, "alice", dir.path());
  Server srv(data, {"--auth-failures", "3"});
  auto bad = srv.client("tdm_not-a-token");
  for (int k = 0; k < 3; ++k) EXPECT_EQ(bad.Get("/runs")->status, 401) << k;
  auto r = bad.Get("/runs");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 429) << r->body;
  const int wait = std::atoi(r->get_header_value("Retry-After").c_str());
  EXPECT_GE(wait, 1);
  EXPECT_LE(wait, 60);
  EXPECT_NE(body_json(r)["detail"].get<std::string>().find("too many failed authentications from 127.0.0.1"),
            std::string::npos);
  // The address, not the token: alice from there waits too ...
  EXPECT_EQ(srv.client(alice).Get("/runs")->status, 429);
  // ... and alice from another address does not.
  const int s = connect_to(srv.port(), "127.0.0.2");
  send_all(s, "GET /runs HTTP/1.1\r\nHost: x\r\nConnection: close\r\nAuthorization: Bearer " + alice + "\r\n\r\n");
  const std::string answer = read_all(s, 30s);
  ::close(s);
  EXPECT_EQ(answer.rfind("HTTP/1.1 200", 0), 0u) << answer.substr(0, 300);
  // /health needs no token and is never limited; requests without a token are not counted.
  EXPECT_EQ(bad.Get("/health")->status, 200);
  const std::string log = srv.log();
  EXPECT_NE(log.find("failed authentication from 127.0.0.1 (the API token is not valid"), std::string::npos) << log;
  EXPECT_NE(log.find("3 failed authentications from 127.0.0.1 within a minute"), std::string::npos) << log;
}

TEST(server_guard, ANonLoopbackHostNeedsTls) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  token_for(data, "alice", dir.path());
  // Refused before it binds: nothing listens beyond loopback here.
  const auto r = run_server_command({"--data", data.string(), "--host", "0.0.0.0", "--port", "0"}, dir.path(), 30);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("without TLS"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--insecure-http"), std::string::npos) << r.err;
  const auto half = run_server_command({"--data", data.string(), "--tls-cert", "c.pem"}, dir.path(), 30);
  EXPECT_EQ(half.code, 2);
  EXPECT_NE(half.err.find("--tls-cert and --tls-key go together"), std::string::npos) << half.err;
  const auto missing = run_server_command(
      {"--data", data.string(), "--port", "0", "--tls-cert", "nope.pem", "--tls-key", "nope.key"}, dir.path(), 30);
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("cannot use --tls-cert nope.pem"), std::string::npos) << missing.err;
}

TEST(server_guard, ADiskQuotaRefusesNewRunsWith507) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const std::string alice = token_for(data, "alice", dir.path());
  const std::string bob = token_for(data, "bob", dir.path());
  Server srv(data, {"--max-disk-per-user", "20K"});
  auto a = srv.client(alice);
  const std::string first = submit(a, radial_spec());  // its files: 46 kB
  ASSERT_EQ(wait_state(a, first, {"succeeded", "failed"})["state"], "succeeded");
  const json info = body_json(a.Get("/service-info"));
  EXPECT_EQ(info["limits"]["max_disk_per_user_bytes"], 20480);
  EXPECT_GT(info["caller"]["disk_used_bytes"].get<double>(), 20480);
  auto r = post_json(a, "/runs", radial_spec());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 507) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_NE(body_json(r)["detail"].get<std::string>().find("quota of 20.0 KiB per user (--max-disk-per-user)"),
            std::string::npos)
      << r->body;
  // Another user's runs are theirs to count.
  auto b = srv.client(bob);
  EXPECT_EQ(post_json(b, "/runs", radial_spec())->status, 201);
  // Deleting frees the quota.
  EXPECT_EQ(a.Delete(("/runs/" + first).c_str())->status, 204);
  EXPECT_EQ(post_json(a, "/runs", radial_spec())->status, 201);
}
