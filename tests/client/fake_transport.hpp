#pragma once
// The client tests' fixtures: a scripted server (answers by "METHOD path" in order,
// records every request, streams bodies in the chunks given), and whole demctl commands
// run against it.

#include <gtest/gtest.h>

#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "problem.hpp"
#include "temp_dir.hpp"
#include "transport.hpp"

namespace tube::client::testing {

struct Scripted {
  HttpResponse response;
  std::vector<std::string> chunks;  // stream(): the 2xx body in these pieces
  bool drop = false;                // throw TransportError instead of answering
};

class FakeTransport : public Transport {
 public:
  // Queues an answer for "METHOD path"; the last one queued for a key repeats.
  void on(const std::string& key, Scripted s) { script_[key].push_back(std::move(s)); }
  void on(const std::string& key, int status, std::string body, std::string content_type = "application/json") {
    on(key, Scripted{{status, std::move(body), std::move(content_type), ""}, {}, false});
  }

  HttpResponse send(const HttpRequest& req) override {
    requests.push_back(req);
    const Scripted s = next(req);
    if (s.drop) throw TransportError("connection refused (fake)");
    return s.response;
  }

  HttpResponse stream(const HttpRequest& req, const std::function<bool(std::string_view)>& on_data, int) override {
    requests.push_back(req);
    const Scripted s = next(req);
    if (s.drop) throw TransportError("connection dropped (fake)");
    HttpResponse r = s.response;
    if (r.status < 200 || r.status >= 300) return r;
    for (const auto& c : s.chunks)
      if (!on_data(c)) break;
    r.body.clear();
    return r;
  }

  std::vector<HttpRequest> requests;

 private:
  Scripted next(const HttpRequest& req) {
    const std::string key = req.method + " " + req.path;
    auto it = script_.find(key);
    if (it == script_.end() || it->second.empty())
      return Scripted{{599, R"({"title":"unscripted request","detail":")" + key + R"("})", "application/json", ""}, {}, false};
    Scripted s = it->second.front();
    if (it->second.size() > 1) it->second.pop_front();
    return s;
  }

  std::map<std::string, std::deque<Scripted>> script_;
};

// A command's exit code and what it printed.
struct Outcome {
  int rc = -1;
  std::string out, err;
};

// Runs demctl commands whole against `server`; the files they read and write go in `dir`.
class CommandTest : public ::testing::Test {
 protected:
  // `argv` without the program name; `stdin_text` is what `-` reads. TransportError and
  // UsageError become their exit codes, as in demctl_main.
  Outcome run(std::vector<std::string> argv, const std::string& stdin_text = "") {
    std::istringstream in(stdin_text);
    std::ostringstream out, err;
    Io io{in, out, err, false, [this](double s) { slept += s; }};
    Outcome r;
    try {
      r.rc = run_command(parse_args(argv, [](const char*) -> const char* { return nullptr; }), server, io);
    } catch (const TransportError& e) {
      r.rc = kExitServer;
      err << e.what();
    } catch (const UsageError& e) {
      r.rc = kExitUsage;
      err << e.what();
    }
    r.out = out.str();
    r.err = err.str();
    return r;
  }

  // The file `name` in `dir`, holding `text`.
  std::filesystem::path temp(const std::string& name, const std::string& text) {
    const std::filesystem::path p = dir / name;
    std::ofstream(p) << text;
    return p;
  }

  // An event stream's 200 answer, its body in these chunks.
  static Scripted events(std::vector<std::string> chunks) {
    return Scripted{{200, "", "text/event-stream", ""}, std::move(chunks), false};
  }

  FakeTransport server;
  tube::test::TempDir dir{"tube-client-test"};
  double slept = 0;  // what the command slept (Io::sleep), in seconds
};

}  // namespace tube::client::testing
