#include "campaign_json.hpp"

#include <algorithm>
#include <map>

namespace tube::server {

using nlohmann::json;

json campaign_of_run(const std::string& campaign_id, const std::optional<std::string>& member) {
  json j = {{"id", campaign_id}};
  if (member) {
    const json m = campaign::parse_or(*member, json::object());
    for (const char* k : {"stage", "index", "point", "seed"})
      if (m.contains(k)) j[k] = m[k];
  }
  return j;
}

namespace campaign {

json parse_or(const std::string& text, json fallback) {
  try {
    return json::parse(text);
  } catch (const json::exception&) {
    return fallback;
  }
}

json member_of(const RunRecord& r) {
  return r.campaign_member ? parse_or(*r.campaign_member, json::object()) : json::object();
}

std::string stage_of(const RunRecord& r) {
  const json m = member_of(r);
  return m.contains("stage") && m["stage"].is_string() ? m["stage"].get<std::string>() : "base";
}

std::string first_line(const std::optional<std::string>& text) {
  if (!text) return "";
  return text->substr(0, text->find('\n'));
}

namespace {

struct Progress {
  std::map<std::string, std::int64_t> counts;
  std::int64_t total = 0, finished = 0;
  double progress = 0;  // mean over the members, a finished member counting 1
  std::string state;
};

Progress progress_of(const CampaignRecord& c, const std::vector<RunRecord>& members) {
  Progress p;
  for (const char* s : kStates) p.counts[s] = 0;
  double sum = 0;
  for (const RunRecord& r : members) {
    ++p.counts[r.state];
    ++p.total;
    const bool fin = is_final_state(r.state);
    p.finished += fin ? 1 : 0;
    sum += fin ? 1.0 : std::clamp(r.progress, 0.0, 1.0);
  }
  p.progress = p.total ? sum / static_cast<double>(p.total) : 1.0;
  // The campaign's state, in the runs' words: queued until a member starts, running
  // while one is unfinished, then succeeded (all), canceled (it was), or failed.
  if (p.finished < p.total)
    p.state = p.counts["queued"] == p.total ? "queued" : "running";
  else if (p.counts["succeeded"] == p.total)
    p.state = "succeeded";
  else
    p.state = c.canceled_at ? "canceled" : "failed";
  return p;
}

}  // namespace

json campaign_json(const CampaignRecord& c, const std::vector<RunRecord>& members, bool full) {
  const Progress pr = progress_of(c, members);
  const std::string self = "/campaigns/" + c.id;
  json j = {{"id", c.id},
            {"name", c.name},
            {"owner", c.owner},
            {"created_at", c.created_at},
            {"canceled_at", c.canceled_at ? json(*c.canceled_at) : json(nullptr)},
            {"state", pr.state},
            {"parameters", parse_or(c.parameters, json::array())},
            {"seeds", parse_or(c.seeds, json::array())},
            {"kinds", parse_or(c.kinds, json::object())},
            {"members_total", pr.total},
            {"finished", pr.finished},
            {"counts", pr.counts},
            {"progress", pr.progress},
            {"links",
             {{"self", self},
              {"table", self + "/table"},
              {"stats", self + "/stats"},
              {"history", self + "/history"},
              {"cancel", self + "/cancel"}}}};
  if (!full) return j;
  j["request"] = parse_or(c.request, nullptr);
  json list = json::array();
  for (const RunRecord& r : members) {
    const json m = member_of(r);
    json e = {{"id", r.id},
              {"name", r.name},
              {"kind", r.kind},
              {"stage", m.value("stage", "base")},
              {"index", m.value("index", json(nullptr))},
              {"point", m.value("point", json::object())},
              {"seed", m.value("seed", json(nullptr))},
              {"state", r.state},
              {"progress", r.progress},
              {"error", r.error ? json(first_line(r.error)) : json(nullptr)},
              {"links", {{"self", "/runs/" + r.id}}}};
    if (r.sample_run) e["sample_run"] = *r.sample_run;
    list.push_back(std::move(e));
  }
  j["members"] = std::move(list);
  return j;
}

}  // namespace campaign
}  // namespace tube::server
