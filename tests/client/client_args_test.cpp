// demctl's command line: global options anywhere, defaults from the environment, and
// every kind of usage error (exit code 2).
#include <gtest/gtest.h>

#include "args.hpp"

namespace tube::client {
namespace {

Getenv env(std::string server = "", std::string token = "") {
  // The strings live in the closure, as long as the parse that calls it.
  return [server, token](const char* name) -> const char* {
    if (std::string(name) == "TUBE_SERVER") return server.empty() ? nullptr : server.c_str();
    if (std::string(name) == "TUBE_TOKEN") return token.empty() ? nullptr : token.c_str();
    return nullptr;
  };
}

Args parse(std::vector<std::string> argv, const Getenv& e = env()) { return parse_args(argv, e); }

TEST(ClientArgs, DefaultsComeFromTheEnvironmentThenTheBuiltInServer) {
  const Args plain = parse({"health"});
  EXPECT_EQ(plain.server, "http://127.0.0.1:8080");
  EXPECT_EQ(plain.token, "");
  const Args from_env = parse({"health"}, env("http://lab:9000", "s3cret"));
  EXPECT_EQ(from_env.server, "http://lab:9000");
  EXPECT_EQ(from_env.token, "s3cret");
  const Args flags = parse({"--server", "http://x:1", "health", "--token=t2"}, env("http://lab:9000", "s3cret"));
  EXPECT_EQ(flags.server, "http://x:1");
  EXPECT_EQ(flags.token, "t2");
}

TEST(ClientArgs, CommandOptionsBeforeOrAfterThePositional) {
  const Args a = parse({"history", "--csv", "abc", "--columns", "step,time"});
  EXPECT_EQ(a.command, "history");
  ASSERT_EQ(a.positional.size(), 1u);
  EXPECT_EQ(a.positional[0], "abc");
  EXPECT_TRUE(a.flag("--csv"));
  EXPECT_EQ(a.value("--columns").value_or(""), "step,time");

  const Args d = parse({"download", "abc", "-o", "out.h5"});
  EXPECT_EQ(d.value("--output").value_or(""), "out.h5");
  const Args l = parse({"list", "--state=running", "--kind", "radial", "--limit", "5", "--json"});
  EXPECT_EQ(l.value("--state").value_or(""), "running");
  EXPECT_EQ(l.value("--kind").value_or(""), "radial");
  EXPECT_EQ(l.value("--limit").value_or(""), "5");
  EXPECT_TRUE(l.flag("--json"));
  EXPECT_FALSE(l.flag("--csv"));
}

TEST(ClientArgs, DashIsStdinAndDoubleDashEndsOptions) {
  EXPECT_EQ(parse({"submit", "-"}).positional[0], "-");
  EXPECT_EQ(parse({"show", "--", "--weird-id"}).positional[0], "--weird-id");
}

TEST(ClientArgs, HelpAndVersionNeedNoCommand) {
  EXPECT_TRUE(parse({"--help"}).help);
  EXPECT_TRUE(parse({"-h"}).help);
  EXPECT_TRUE(parse({"help"}).help);
  EXPECT_TRUE(parse({"submit", "--help"}).help);  // even without the FILE
  EXPECT_TRUE(parse({"--version"}).version);
}

TEST(ClientArgs, UsageErrorsSayWhatIsWrong) {
  auto message = [](std::vector<std::string> argv) {
    try {
      parse(argv);
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(message({}), "missing command");
  EXPECT_EQ(message({"frobnicate"}), "unknown command 'frobnicate'");
  EXPECT_EQ(message({"show"}), "'show' needs ID");
  EXPECT_EQ(message({"submit"}), "'submit' needs FILE");
  EXPECT_EQ(message({"show", "a", "b"}), "unexpected argument 'b'");
  EXPECT_EQ(message({"show", "a", "--wait"}), "'show' takes no option --wait");
  EXPECT_EQ(message({"list", "--bogus"}), "'list' takes no option --bogus");
  EXPECT_EQ(message({"list", "--state"}), "--state needs a value");
  EXPECT_EQ(message({"--server"}), "--server needs a value");
  EXPECT_EQ(message({"submit", "f.json", "--wait=yes"}), "--wait takes no value");
  EXPECT_NE(message({"list", "--state", "done"}).find("--state must be queued, running"), std::string::npos);
  EXPECT_NE(message({"list", "--limit", "0"}).find("--limit must be a positive integer"), std::string::npos);
  EXPECT_NE(message({"list", "--limit", "x"}).find("--limit must be a positive integer"), std::string::npos);
  EXPECT_EQ(message({"show", ""}), "empty ID");
}

TEST(ClientArgs, RunStates) {
  for (const char* s : {"queued", "running", "succeeded", "failed", "canceled"}) EXPECT_TRUE(is_run_state(s)) << s;
  EXPECT_FALSE(is_run_state("done"));
  EXPECT_TRUE(is_final_state("canceled"));
  EXPECT_FALSE(is_final_state("running"));
}

TEST(ClientArgs, HelpListsEveryExitCode) {
  const std::string help = kHelp;
  for (const char* line : {"  0  success", "  1  the run failed", "  2  usage error", "  3  invalid spec", "  4  not found",
                           "  5  not authorised", "  6  conflict or limit", "  7  server unreachable"})
    EXPECT_NE(help.find(line), std::string::npos) << line;
  for (const char* cmd : {"submit FILE", "list", "show ID", "watch ID", "cancel ID", "history ID", "download ID", "log ID",
                          "delete ID", "health", "--server URL", "--token T", "TUBE_SERVER", "TUBE_TOKEN"})
    EXPECT_NE(help.find(cmd), std::string::npos) << cmd;
}

}  // namespace
}  // namespace tube::client
