#pragma once
// A scripted server for the client tests: answers by "METHOD path" in order, records
// every request, and streams bodies in the chunks given.

#include <deque>
#include <map>
#include <string>
#include <vector>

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

}  // namespace tube::client::testing
