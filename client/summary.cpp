#include "summary.hpp"

#include <algorithm>
#include <cstdio>
#include <ostream>
#include <vector>

#include <nlohmann/json.hpp>

#include "problem.hpp"
#include "url.hpp"

namespace tube::client {

namespace {

using nlohmann::json;

std::string value_text(const json& v) {
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
    return buf;
  }
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

}  // namespace

int summary_command(const Args& a, Transport& t, Io& io) {
  const std::string& id = a.positional[0];
  const HttpResponse r = t.send({"GET", "/runs/" + url_encode(id), "", ""});
  if (r.status < 200 || r.status >= 300) {
    io.err << "demctl: summary " << id << ": " << describe_problem(r.status, r.body);
    return exit_code_for_status(r.status);
  }
  const json run = json::parse(r.body, nullptr, false);
  if (!run.is_object()) {
    io.err << "demctl: summary " << id << ": the server's answer is not the expected JSON\n";
    return kExitServer;
  }
  const json& summary = run.contains("summary") ? run["summary"] : json();
  if (!summary.is_object()) {
    io.err << "demctl: run " << id << " has no summary yet (it is " << run.value("state", std::string("?"))
           << "; the summary is written when it ends)\n";
    return kExitNotFound;
  }
  // The contract; a server before it has none: the fields then go out without units.
  json q = json::object();
  const HttpResponse qr = t.send({"GET", "/quantities", "", ""});
  if (qr.status == 200) q = json::parse(qr.body, nullptr, false);
  const json fields = q.is_object() && q.contains("summary") ? q["summary"] : json::object();
  const bool all = a.flag("--all");
  struct Row {
    std::string name, value, unit, description;
  };
  std::vector<Row> rows[3];  // result (and unknown), run, internal
  std::size_t w_name = 0, w_value = 0, w_unit = 0;
  for (const auto& [k, v] : summary.items()) {
    const json e = fields.contains(k) ? fields[k] : json::object();
    const std::string group = e.value("group", std::string("result"));
    const int g = group == "run" ? 1 : group == "internal" ? 2 : 0;
    if (g == 2 && !all) continue;
    Row row{k, value_text(v), e.contains("unit") && e["unit"].is_string() ? e["unit"].get<std::string>() : "",
            e.value("description", std::string())};
    if (row.value.size() > 60) row.value = row.value.substr(0, 57) + "...";
    w_name = std::max(w_name, row.name.size());
    w_value = std::max(w_value, row.value.size());
    w_unit = std::max(w_unit, row.unit.size());
    rows[g].push_back(std::move(row));
  }
  const char* titles[3] = {"results", "run", "internals"};
  for (int g = 0; g < 3; ++g) {
    if (rows[g].empty()) continue;
    io.out << "# " << titles[g] << "\n";
    for (const Row& row : rows[g]) {
      std::string line = row.name + std::string(w_name + 2 - row.name.size(), ' ') + row.value +
                         std::string(w_value + 2 - row.value.size(), ' ') + row.unit;
      if (!row.description.empty()) line += std::string(w_unit + 2 - row.unit.size(), ' ') + row.description;
      while (!line.empty() && line.back() == ' ') line.pop_back();
      io.out << line << "\n";
    }
  }
  if (!all && summary.size() > rows[0].size() + rows[1].size())
    io.err << "demctl: " << summary.size() - rows[0].size() - rows[1].size() << " internal field(s) not shown (--all)\n";
  return kExitOk;
}

}  // namespace tube::client
