#include "campaign_commands.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "command_util.hpp"
#include "format.hpp"
#include "problem.hpp"
#include "progress.hpp"

namespace tube::client {

namespace {

using nlohmann::json;

constexpr int kMaxConsecutiveFailures = 5;
constexpr double kPollS = 1.0;

std::string campaign_path(const std::string& id) { return "/campaigns/" + url_encode(id); }

std::string text_of(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || j[key].is_null()) return "-";
  return j[key].is_string() ? j[key].get<std::string>() : j[key].dump();
}

std::string number(const json& v) {
  if (!v.is_number()) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
  return buf;
}

// Columns padded to their widest cell, two spaces apart.
std::string aligned(const std::vector<std::vector<std::string>>& rows, const std::string& indent = "") {
  std::vector<std::size_t> width;
  for (const auto& r : rows)
    for (std::size_t k = 0; k < r.size(); ++k) {
      if (width.size() <= k) width.push_back(0);
      width[k] = std::max(width[k], r[k].size());
    }
  std::string out;
  for (const auto& r : rows) {
    std::string line = indent;
    for (std::size_t k = 0; k < r.size(); ++k) {
      line += r[k];
      if (k + 1 < r.size()) line += std::string(width[k] - r[k].size() + 2, ' ');
    }
    out += line + "\n";
  }
  return out;
}

// A list like --columns, but names may be JSON pointers ("/deposition/friction").
std::vector<std::string> parse_names(const std::string& list, const std::string& option) {
  std::vector<std::string> out;
  std::stringstream in(list);
  std::string name;
  while (std::getline(in, name, ',')) {
    name.erase(0, name.find_first_not_of(' '));
    name.erase(name.find_last_not_of(' ') + 1);
    if (name.empty()) throw UsageError(option + " has an empty name in '" + list + "'");
    out.push_back(name);
  }
  if (out.empty()) throw UsageError(option + " needs at least one name");
  return out;
}

// Follows a campaign to its end by polling it (one request a second: it survives a
// server restart as it is), with one progress bar: the members' mean progress.
int follow(const std::string& id, Transport& t, Io& io) {
  ProgressReporter bar(io.err, io.err_is_terminal, "campaign " + id);
  int failures = 0;
  json k;
  for (;;) {
    HttpResponse r;
    try {
      r = t.send({"GET", campaign_path(id), "", ""});
      failures = 0;
    } catch (const TransportError&) {
      if (++failures >= kMaxConsecutiveFailures) {
        bar.finish();
        throw;
      }
      io.sleep(kPollS);
      continue;
    }
    if (!ok(r.status)) {
      bar.finish();
      return report(r, io, "campaign " + id);
    }
    k = json::parse(r.body, nullptr, false);
    if (!k.is_object() || !k.contains("members_total")) {
      bar.finish();
      return unexpected(r, io, "campaign " + id);
    }
    const std::int64_t total = k.value("members_total", 0), finished = k.value("finished", 0);
    const json counts = k.value("counts", json::object());
    const std::int64_t failed = counts.value("failed", 0), canceled = counts.value("canceled", 0);
    std::string state = k.value("state", std::string("?")) + " " + std::to_string(finished) + "/" + std::to_string(total);
    if (failed) state += ", " + std::to_string(failed) + " failed";
    if (canceled) state += ", " + std::to_string(canceled) + " canceled";
    bar.update(k.value("progress", 0.0), state);
    if (finished >= total) break;
    io.sleep(kPollS);
  }
  bar.finish();
  if (k.value("state", std::string()) == "succeeded") return kExitOk;
  io.err << "demctl: campaign " << id << " " << k.value("state", std::string()) << ": "
         << k.value("counts", json::object()).value("succeeded", 0) << " of " << k.value("members_total", 0) << " members succeeded\n";
  for (const auto& m : k.value("members", json::array()))
    if (m.value("state", std::string()) != "succeeded")
      io.err << "  " << text_of(m, "id") << " " << text_of(m, "stage") << " " << text_of(m, "state")
             << (m.contains("error") && m["error"].is_string() ? ": " + m["error"].get<std::string>() : "") << "\n";
  return kExitRunFailed;
}

int submit(const Args& a, Transport& t, Io& io) {
  const std::string& file = a.positional[0];
  std::string text;
  if (const int rc = read_json_file(file, io, text); rc != kExitOk) return rc;
  const HttpResponse r = t.send({"POST", "/campaigns", text, "application/json"});
  if (!ok(r.status)) return report(r, io, "campaign submit " + file);
  const json j = json::parse(r.body, nullptr, false);
  if (!j.is_object() || !j.contains("id") || !j["id"].is_string()) return unexpected(r, io, "campaign submit " + file);
  const std::string id = j["id"];
  io.out << id << "\n";
  io.out.flush();
  io.err << "demctl: campaign " << id << ": " << j.value("members_total", 0) << " member runs queued\n";
  if (!a.flag("--wait")) return kExitOk;
  return follow(id, t, io);
}

int get_and_print(const std::string& path, const std::string& what, bool pretty, Transport& t, Io& io) {
  const HttpResponse r = t.send({"GET", path, "", ""});
  if (!ok(r.status)) return report(r, io, what);
  const json j = pretty ? json::parse(r.body, nullptr, false) : json();
  if (pretty && !j.is_discarded()) {
    io.out << j.dump(2) << "\n";
  } else {
    io.out << r.body;
    if (!r.body.empty() && r.body.back() != '\n') io.out << "\n";
  }
  return kExitOk;
}

}  // namespace

std::string campaigns_table(const json& answer) {
  std::vector<std::vector<std::string>> rows = {{"ID", "NAME", "STATE", "MEMBERS", "DONE", "CREATED"}};
  for (const auto& k : answer.value("campaigns", json::array())) {
    const std::string name = text_of(k, "name");
    rows.push_back({text_of(k, "id"), name.empty() ? "-" : name, text_of(k, "state"), text_of(k, "members_total"),
                    text_of(k, "finished") + "/" + text_of(k, "members_total"), format_time(k.value("created_at", json()))});
  }
  return aligned(rows);
}

std::string stats_text(const json& stats, const std::vector<std::string>& fields) {
  std::string out;
  const json params = stats.value("parameters", json::array());
  for (const auto& g : stats.value("groups", json::array())) {
    std::string point;
    for (const auto& p : params) {
      const std::string ptr = p.get<std::string>();
      const json point_json = g.value("point", json::object());
      if (!point_json.contains(ptr)) continue;
      const json& v = point_json[ptr];
      point += (point.empty() ? "" : ", ") + ptr.substr(1) + "=" + (v.is_string() ? v.get<std::string>() : v.dump());
    }
    out += text_of(g, "stage") + " " + text_of(g, "kind") + (point.empty() ? "" : " " + point) + ": " +
           text_of(g, "succeeded") + " succeeded, " + text_of(g, "failed") + " failed, " + text_of(g, "canceled") +
           " canceled, " + text_of(g, "unfinished") + " unfinished\n";
    std::vector<std::vector<std::string>> rows = {{"FIELD", "N", "MEAN", "SD", "MIN", "MAX"}};
    const json f = g.value("fields", json::object());
    std::vector<std::string> names = fields;
    if (names.empty())
      for (const auto& [key, v] : f.items()) names.push_back(key);
    for (const std::string& key : names) {
      if (!f.contains(key)) {
        if (!fields.empty()) rows.push_back({key, "0", "-", "-", "-", "-"});
        continue;
      }
      const json& s = f[key];
      rows.push_back({key, text_of(s, "count"), number(s["mean"]), number(s["std"]), number(s["min"]), number(s["max"])});
    }
    if (rows.size() > 1) out += aligned(rows, "  ");
  }
  if (!out.empty()) out += "(SD: sample standard deviation, n - 1; N: succeeded members with the field)\n";
  return out;
}

int run_campaign_command(const Args& a, Transport& t, Io& io) {
  const std::string& c = a.command;
  const std::string id = a.positional.empty() ? "" : a.positional[0];
  if (c == "campaign submit") return submit(a, t, io);
  if (c == "campaign list") {
    const std::string query = query_of(a, {{"--limit", "limit"}, {"--page-token", "page_token"}});
    const HttpResponse r = t.send({"GET", "/campaigns" + query, "", ""});
    if (!ok(r.status)) return report(r, io, "campaign list");
    const json j = json::parse(r.body, nullptr, false);
    if (!j.is_object() || !j.contains("campaigns")) return unexpected(r, io, "campaign list");
    if (a.flag("--json")) {
      io.out << j.dump(2) << "\n";
      return kExitOk;
    }
    io.out << campaigns_table(j);
    if (j.contains("next_page_token") && j["next_page_token"].is_string())
      io.err << "more campaigns: demctl campaign list --page-token " << j["next_page_token"].get<std::string>() << "\n";
    return kExitOk;
  }
  if (c == "campaign show") return get_and_print(campaign_path(id), c + " " + id, true, t, io);
  if (c == "campaign table") {
    std::string query = a.flag("--csv") ? "?format=csv" : "?format=json";
    if (const auto cols = a.value("--columns")) {
      std::string joined;
      for (const auto& n : parse_names(*cols, "--columns"))
        joined.append(joined.empty() ? "" : ",").append(url_encode(n));  // appends: GCC 12's false -Wrestrict
      query += "&columns=" + joined;
    }
    return get_and_print(campaign_path(id) + "/table" + query, c + " " + id, false, t, io);
  }
  if (c == "campaign stats") {
    const std::vector<std::string> fields =
        a.value("--fields") ? parse_names(*a.value("--fields"), "--fields") : std::vector<std::string>{};
    const HttpResponse r = t.send({"GET", campaign_path(id) + "/stats", "", ""});
    if (!ok(r.status)) return report(r, io, c + " " + id);
    const json j = json::parse(r.body, nullptr, false);
    if (!j.is_object() || !j.contains("groups")) return unexpected(r, io, c + " " + id);
    if (a.flag("--json")) {
      io.out << j.dump(2) << "\n";
    } else {
      io.out << stats_text(j, fields);
    }
    return kExitOk;
  }
  if (c == "campaign cancel") {
    const HttpResponse r = t.send({"POST", campaign_path(id) + "/cancel", "", "application/json"});
    if (!ok(r.status)) return report(r, io, c + " " + id);
    io.out << id << " cancel requested\n";
    return kExitOk;
  }
  if (c == "campaign delete") {
    const HttpResponse r = t.send({"DELETE", campaign_path(id), "", ""});
    if (!ok(r.status)) return report(r, io, c + " " + id);
    io.err << "demctl: deleted campaign " << id << " and its member runs\n";
    return kExitOk;
  }
  throw UsageError("unknown command '" + c + "'");
}

}  // namespace tube::client
