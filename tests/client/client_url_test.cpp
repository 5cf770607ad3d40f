// The --server URL as demctl splits it.
#include <gtest/gtest.h>

#include "args.hpp"
#include "url.hpp"

namespace tube::client {
namespace {

TEST(ClientUrl, SchemeHostPortAndBasePath) {
  const ServerUrl u = parse_server_url("http://127.0.0.1:8080");
  EXPECT_EQ(u.scheme, "http");
  EXPECT_EQ(u.host, "127.0.0.1");
  EXPECT_EQ(u.port, 8080);
  EXPECT_EQ(u.base_path, "");
  EXPECT_EQ(u.origin(), "http://127.0.0.1:8080");

  const ServerUrl b = parse_server_url("HTTPS://lab.example.org/tube/");
  EXPECT_EQ(b.scheme, "https");
  EXPECT_EQ(b.port, 443);
  EXPECT_EQ(b.base_path, "/tube");
  EXPECT_EQ(parse_server_url("http://h").port, 80);
}

TEST(ClientUrl, NoSchemeMeansHttpAndIpv6IsBracketed) {
  const ServerUrl u = parse_server_url("localhost:9000");
  EXPECT_EQ(u.scheme, "http");
  EXPECT_EQ(u.host, "localhost");
  EXPECT_EQ(u.port, 9000);
  const ServerUrl v6 = parse_server_url("http://[::1]:8081/api");
  EXPECT_EQ(v6.host, "::1");
  EXPECT_EQ(v6.port, 8081);
  EXPECT_EQ(v6.base_path, "/api");
  EXPECT_EQ(v6.origin(), "http://[::1]:8081");
}

TEST(ClientUrl, BadUrlsAreUsageErrors) {
  for (const char* bad : {"ftp://h:1", "http://", "http://:80", "http://h:", "http://h:0", "http://h:65536",
                          "http://h:80x", "http://h/?q=1", "http://u:p@h", "http://[::1", "http://[::1]x"})
    EXPECT_THROW(parse_server_url(bad), UsageError) << bad;
}

TEST(ClientUrl, EncodeKeepsUnreservedCharacters) {
  EXPECT_EQ(url_encode("r_AZ-09.~"), "r_AZ-09.~");
  EXPECT_EQ(url_encode("a b/c?&"), "a%20b%2Fc%3F%26");
}

}  // namespace
}  // namespace tube::client
