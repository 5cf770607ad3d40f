#include "campaigns.hpp"

// Before httplib.h: it brings <resolv.h>, whose `_res` macro breaks Eigen (spec/).
#include "spec/parse.hpp"
#include "spec/schema_store.hpp"

#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "http_api.hpp"
#include "ids.hpp"
#include "problem.hpp"

namespace tube::server {

namespace fs = std::filesystem;
using nlohmann::json;
using ojson = nlohmann::ordered_json;

// ---- statistics ---------------------------------------------------------------------

ojson describe(const std::vector<double>& values) {
  std::vector<double> v;
  for (double x : values)
    if (std::isfinite(x)) v.push_back(x);
  ojson out = {{"count", v.size()}, {"mean", nullptr}, {"std", nullptr}, {"min", nullptr}, {"max", nullptr}};
  if (v.empty()) return out;
  // Two passes (mean, then the squared deviations): no cancellation for values far
  // from zero, and the same order of sums every time (the members' submission order).
  double sum = 0;
  for (double x : v) sum += x;
  const double mean = sum / static_cast<double>(v.size());
  out["mean"] = mean;
  if (v.size() >= 2) {
    double ss = 0;
    for (double x : v) ss += (x - mean) * (x - mean);
    out["std"] = std::sqrt(ss / static_cast<double>(v.size() - 1));
  }
  out["min"] = *std::min_element(v.begin(), v.end());
  out["max"] = *std::max_element(v.begin(), v.end());
  return out;
}

std::vector<std::optional<double>> resample(const std::vector<double>& x, const std::vector<double>& y,
                                            const std::vector<double>& grid) {
  std::vector<double> xs, ys;
  for (std::size_t k = 0; k < std::min(x.size(), y.size()); ++k) {
    if (!std::isfinite(x[k]) || !std::isfinite(y[k])) continue;
    if (!xs.empty() && !(x[k] > xs.back())) continue;
    xs.push_back(x[k]);
    ys.push_back(y[k]);
  }
  std::vector<std::optional<double>> out(grid.size());
  if (xs.empty()) return out;
  std::size_t j = 0;  // xs[j] <= g < xs[j + 1] for increasing g
  for (std::size_t k = 0; k < grid.size(); ++k) {
    const double g = grid[k];
    if (g < xs.front() || g > xs.back()) continue;
    if (k > 0 && g < grid[k - 1]) j = 0;  // a grid that is not increasing: search again
    while (j + 1 < xs.size() && xs[j + 1] <= g) ++j;
    if (j + 1 == xs.size()) {
      out[k] = ys[j];  // g == the last x
    } else {
      const double t = (g - xs[j]) / (xs[j + 1] - xs[j]);
      out[k] = ys[j] + t * (ys[j + 1] - ys[j]);
    }
  }
  return out;
}

json campaign_of_run(const std::string& campaign_id, const std::optional<std::string>& member) {
  json j = {{"id", campaign_id}};
  if (member) {
    try {
      const json m = json::parse(*member);
      for (const char* k : {"stage", "index", "point", "seed"})
        if (m.contains(k)) j[k] = m[k];
    } catch (const json::exception&) {
    }
  }
  return j;
}

// ---- the watcher of chained runs --------------------------------------------------------

std::vector<std::string> SampleWatcher::sweep() {
  const auto ids = store_.fail_runs_without_sample(now_rfc3339());
  for (const std::string& id : ids) hub_.publish(id, "state", json({{"id", id}, {"state", "failed"}}).dump(), true);
  return ids;
}

void SampleWatcher::start() {
  stopping_ = false;
  thread_ = std::thread([this] {
    std::uint64_t cursor = hub_.current_seq();
    auto last = std::chrono::steady_clock::now();
    while (!stopping_ && !hub_.stopping()) {
      bool ended = false;
      for (const auto& [id, m] : hub_.wait_any(cursor, std::chrono::milliseconds(1000))) ended = ended || m.final;
      if (!ended && std::chrono::steady_clock::now() - last < std::chrono::seconds(5)) continue;
      last = std::chrono::steady_clock::now();
      try {
        sweep();
      } catch (const std::exception& e) {
        std::cerr << "dem-server: failing the runs of failed samples: " << e.what() << "\n";
      }
    }
  });
}

void SampleWatcher::stop() {
  stopping_ = true;
  if (thread_.joinable()) thread_.join();
}

namespace {

// ---- the request ----------------------------------------------------------------------

struct Vary {
  std::string pointer;  // "" when it was not a pointer (the request is refused then)
  json values;          // a non-empty array
  std::size_t at = 0;   // its index in the request's vary list
};

struct Plan {
  std::string name;
  json base, then;  // then: null without a second stage
  std::string base_kind, then_kind;
  std::vector<Vary> vary;
  std::vector<std::int64_t> seeds;  // empty: each member keeps the base's seed
  bool seeds_is_count = false;      // "seeds": N (the seeds 1..N)
  std::size_t points = 1;           // parameter points: the product of the value counts
  std::size_t per_stage() const { return points * std::max<std::size_t>(1, seeds.size()); }
  std::size_t members() const { return per_stage() * (then.is_null() ? 1 : 2); }
};

std::vector<std::string> pointer_tokens(const std::string& ptr) {
  std::vector<std::string> out;
  std::size_t at = 1;
  while (at <= ptr.size()) {
    const std::size_t slash = ptr.find('/', at);
    const std::string raw = ptr.substr(at, slash == std::string::npos ? std::string::npos : slash - at);
    std::string t;
    for (std::size_t k = 0; k < raw.size(); ++k) {
      if (raw[k] == '~' && k + 1 < raw.size() && (raw[k + 1] == '0' || raw[k + 1] == '1')) {
        t.push_back(raw[++k] == '1' ? '/' : '~');
      } else {
        t.push_back(raw[k]);
      }
    }
    out.push_back(t);
    if (slash == std::string::npos) break;
    at = slash + 1;
  }
  return out;
}

bool is_prefix_pointer(const std::string& a, const std::string& b) {  // a == b, or b is below a
  return b == a || (b.size() > a.size() && b.compare(0, a.size(), a) == 0 && b[a.size()] == '/');
}

json error(const std::string& pointer, const std::string& message) {
  return {{"pointer", pointer}, {"message", message}};
}

// At most this many errors are listed in one answer (the count says how many there are).
constexpr std::size_t kMaxErrors = 100;

HttpError invalid(json errors, const std::string& what = "the campaign is not valid") {
  const std::size_t n = errors.size();
  if (n > kMaxErrors) errors.erase(errors.begin() + static_cast<std::ptrdiff_t>(kMaxErrors), errors.end());
  return HttpError(422, what + ": " + std::to_string(n) + " problem(s)" +
                            (n > kMaxErrors ? " (the first " + std::to_string(kMaxErrors) + " listed)" : ""),
                   errors);
}

Plan parse_request(const json& doc, std::size_t max_members) {
  json errors = json::array();
  Plan p;
  if (!doc.is_object()) throw invalid(json::array({error("", "a campaign is a JSON object: {name, base, vary, seeds, then}")}));
  for (const auto& [key, v] : doc.items())
    if (key != "name" && key != "base" && key != "vary" && key != "seeds" && key != "then")
      errors.push_back(error("/" + key, "unknown key: a campaign has name, base, vary, seeds and then"));
  if (doc.contains("name")) {
    if (doc["name"].is_string()) p.name = doc["name"].get<std::string>();
    else errors.push_back(error("/name", "must be a string"));
  }
  const auto kinds = run_kinds();
  auto kind_of = [&](const char* key) -> std::string {
    const std::string at = std::string("/") + key;
    if (!doc.contains(key)) {
      if (std::string(key) == "base") errors.push_back(error(at, "required: the run spec every member starts from"));
      return "";
    }
    const json& s = doc[key];
    if (!s.is_object()) {
      errors.push_back(error(at, "must be a run spec (a JSON object with a kind)"));
      return "";
    }
    if (!s.contains("kind") || !s["kind"].is_string() ||
        std::find(kinds.begin(), kinds.end(), s["kind"].get<std::string>()) == kinds.end()) {
      errors.push_back(error(at + "/kind", "must be one of " + json(kinds).dump()));
      return "";
    }
    if (s.contains("name") && !s["name"].is_string()) errors.push_back(error(at + "/name", "must be a string"));
    return s["kind"].get<std::string>();
  };
  p.base_kind = kind_of("base");
  if (!p.base_kind.empty()) p.base = doc["base"];
  if (doc.contains("then")) {
    p.then_kind = kind_of("then");
    if (!p.then_kind.empty()) {
      p.then = doc["then"];
      // The second stage runs on the first stage's result: today an oedometer on a
      // deposition (a later kind that reads a run's result joins here).
      if (p.then_kind != "oedometer")
        errors.push_back(error("/then/kind", "must be \"oedometer\": the second stage runs on each first-stage "
                                             "member's result, and the oedometer is the kind that reads one"));
      else if (!p.base_kind.empty() && p.base_kind != "deposition")
        errors.push_back(error("/base/kind", "must be \"deposition\" with then: each oedometer of the second stage "
                                             "compresses the sample its first-stage member deposited"));
      // The sample is set by the campaign; only whether an unsettled one is accepted
      // (a deposition stopped at its max_time, at_rest: false) is the user's to say.
      if (p.then.contains("oedometer") && p.then["oedometer"].is_object() && p.then["oedometer"].contains("sample")) {
        const json& s = p.then["oedometer"]["sample"];
        bool others = !s.is_object();
        for (auto it = s.is_object() ? s.begin() : s.end(); it != s.end(); ++it) others = others || it.key() != "accept_unsettled";
        if (others)
          errors.push_back(error("/then/oedometer/sample",
                                 "set by the campaign: each second-stage member's sample is its first-stage member "
                                 "(only accept_unsettled may be given)"));
      }
    }
  }
  // Seeds: N (1..N) or a list of distinct seeds.
  if (doc.contains("seeds")) {
    const json& s = doc["seeds"];
    if (s.is_number_integer() && s.get<std::int64_t>() >= 1) {
      const std::int64_t n = s.get<std::int64_t>();
      if (static_cast<std::uint64_t>(n) > max_members) {
        errors.push_back(error("/seeds", std::to_string(n) + " seeds: at most " + std::to_string(max_members) +
                                             " members per campaign on this server (--max-campaign-members)"));
      } else {
        for (std::int64_t k = 1; k <= n; ++k) p.seeds.push_back(k);
        p.seeds_is_count = true;
      }
    } else if (s.is_array() && !s.empty()) {
      std::set<std::int64_t> seen;
      for (std::size_t k = 0; k < s.size(); ++k) {
        if (!s[k].is_number_integer() || s[k].get<std::int64_t>() < 0) {
          errors.push_back(error("/seeds/" + std::to_string(k), "must be a whole number >= 0 (a seed)"));
        } else if (!seen.insert(s[k].get<std::int64_t>()).second) {
          errors.push_back(error("/seeds/" + std::to_string(k), "repeats the seed " + s[k].dump()));
        } else {
          p.seeds.push_back(s[k].get<std::int64_t>());
        }
      }
    } else {
      errors.push_back(error("/seeds", "must be a count of seeds >= 1 (the seeds 1..N) or a non-empty list of seeds"));
    }
    for (const char* stage : {"base", "then"})
      if (doc.contains(stage) && doc[stage].is_object() && doc[stage].contains("seed"))
        errors.push_back(error(std::string("/") + stage + "/seed",
                               "the campaign's seeds set each member's seed: leave seed out here, or leave seeds out"));
  }
  // The varied parameters.
  if (doc.contains("vary")) {
    const json& vary = doc["vary"];
    if (!vary.is_array()) {
      errors.push_back(error("/vary", "must be a list of {\"pointer\": \"/group/key\", \"values\": [...]}"));
    } else {
      const json* schema = nullptr;
      if (const auto* ks = p.base_kind.empty() ? nullptr : spec_detail::find_kind_schema(p.base_kind)) schema = &ks->doc;
      for (std::size_t i = 0; i < vary.size(); ++i) {
        const std::string at = "/vary/" + std::to_string(i);
        const json& v = vary[i];
        if (!v.is_object()) {
          errors.push_back(error(at, "must be {\"pointer\": \"/group/key\", \"values\": [...]}"));
          continue;
        }
        for (const auto& [key, x] : v.items())
          if (key != "pointer" && key != "values") errors.push_back(error(at + "/" + key, "unknown key: a vary entry has pointer and values"));
        Vary out;
        out.at = i;
        bool ok = true;
        if (!v.contains("pointer") || !v["pointer"].is_string() || v["pointer"].get<std::string>().empty() ||
            v["pointer"].get<std::string>()[0] != '/') {
          errors.push_back(error(at + "/pointer", "must be a JSON pointer into the base spec, e.g. \"/deposition/friction\""));
          ok = false;
        } else {
          out.pointer = v["pointer"].get<std::string>();
          const auto tokens = pointer_tokens(out.pointer);
          std::string why;
          if (out.pointer == "/kind") {
            why = "the kind cannot vary (one campaign, one kind of run)";
          } else if (out.pointer == "/seed" && !p.seeds.empty()) {
            why = "the seeds are given by seeds: vary /seed or give seeds, not both";
          } else if (schema && !spec_detail::schema_node_at(*schema, tokens)) {
            why = "names no property of the " + p.base_kind + " run spec (GET /schemas/" + p.base_kind + ")";
          } else {
            for (const Vary& w : p.vary)
              if (!w.pointer.empty() && why.empty() &&
                  (is_prefix_pointer(w.pointer, out.pointer) || is_prefix_pointer(out.pointer, w.pointer)))
                why = "overlaps /vary/" + std::to_string(w.at) + "/pointer (" + w.pointer + ")";
          }
          if (!why.empty()) {
            errors.push_back(error(at + "/pointer", why));
            ok = false;
          }
        }
        if (!v.contains("values") || !v["values"].is_array() || v["values"].empty()) {
          errors.push_back(error(at + "/values", "must be a non-empty list of the values to run"));
          ok = false;
        } else {
          const json& vals = v["values"];
          std::map<std::string, std::size_t> seen;  // canonical text -> first index
          for (std::size_t k = 0; k < vals.size(); ++k) {
            const auto [it, fresh] = seen.emplace(vals[k].dump(), k);
            if (!fresh) {
              errors.push_back(error(at + "/values/" + std::to_string(k),
                                     "repeats /values/" + std::to_string(it->second) + " (" + it->first + ")"));
              ok = false;
            }
          }
          out.values = vals;
        }
        // Counted for the limit even when something else is wrong (the errors win).
        if (ok || (v.contains("values") && v["values"].is_array())) p.vary.push_back(out);
      }
    }
  }
  // The limit, with a product that cannot overflow.
  std::size_t points = 1;
  for (const Vary& v : p.vary) {
    const std::size_t n = std::max<std::size_t>(1, v.values.size());
    points = points > std::numeric_limits<std::size_t>::max() / n ? std::numeric_limits<std::size_t>::max() : points * n;
  }
  p.points = points;
  const std::size_t seeds = std::max<std::size_t>(1, p.seeds.size());
  const std::size_t stages = p.then.is_null() ? 1 : 2;
  const bool too_many = points > max_members / seeds / stages;
  if (too_many && errors.empty())
    throw HttpError(422, "the campaign exceeds a limit of this server",
                    json::array({error(p.vary.empty() ? "/seeds" : "/vary",
                                       (points > max_members ? std::string("more than ") + std::to_string(max_members)
                                                             : std::to_string(points * seeds * stages)) +
                                           " members (" + std::to_string(points) + " parameter points x " +
                                           std::to_string(seeds) + " seed(s) x " + std::to_string(stages) +
                                           " stage(s)): at most " + std::to_string(max_members) +
                                           " per campaign on this server (--max-campaign-members)")}));
  if (!errors.empty()) throw invalid(errors);
  return p;
}

// ---- members --------------------------------------------------------------------------

std::string value_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

// "deposition/friction=0.04, seed=2"
std::string point_label(const Plan& p, const std::vector<std::size_t>& idx, std::optional<std::int64_t> seed) {
  std::string out;
  for (std::size_t k = 0; k < p.vary.size(); ++k)
    out += (out.empty() ? "" : ", ") + p.vary[k].pointer.substr(1) + "=" + value_text(p.vary[k].values[idx[k]]);
  if (seed) out += (out.empty() ? "" : ", ") + std::string("seed=") + std::to_string(*seed);
  return out;
}

// Maps a member spec's error pointer to the request: the varied value it came from,
// the seed, or the base (then) spec.
std::string request_pointer(const Plan& p, const std::string& stage, const std::string& spec_ptr,
                            const std::vector<std::size_t>& idx, std::size_t seed_index) {
  if (stage == "base")
    for (std::size_t k = 0; k < p.vary.size(); ++k)
      if (is_prefix_pointer(p.vary[k].pointer, spec_ptr))
        return "/vary/" + std::to_string(p.vary[k].at) + "/values/" + std::to_string(idx[k]) + spec_ptr.substr(p.vary[k].pointer.size());
  if (!p.seeds.empty() && is_prefix_pointer("/seed", spec_ptr))
    return p.seeds_is_count ? "/seeds" : "/seeds/" + std::to_string(seed_index);
  return "/" + stage + spec_ptr;
}

std::string first_line(const std::optional<std::string>& text) {
  if (!text) return "";
  return text->substr(0, text->find('\n'));
}

json member_of(const RunRecord& r) {
  if (!r.campaign_member) return json::object();
  try {
    return json::parse(*r.campaign_member);
  } catch (const json::exception&) {
    return json::object();
  }
}

std::string stage_of(const RunRecord& r) {
  const json m = member_of(r);
  return m.contains("stage") && m["stage"].is_string() ? m["stage"].get<std::string>() : "base";
}

json parse_or(const std::string& text, json fallback) {
  try {
    return json::parse(text);
  } catch (const json::exception&) {
    return fallback;
  }
}

// ---- the campaign as JSON ---------------------------------------------------------------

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

// ---- table, stats, history ----------------------------------------------------------------

// The member's summary as (key, scalar) pairs in the engine's order; nested objects
// and arrays are left out of tables and statistics.
std::vector<std::pair<std::string, ojson>> summary_scalars(const RunRecord& r) {
  std::vector<std::pair<std::string, ojson>> out;
  if (!r.summary) return out;
  ojson s;
  try {
    s = ojson::parse(*r.summary);
  } catch (const ojson::exception&) {
    return out;
  }
  if (!s.is_object()) return out;
  for (auto it = s.begin(); it != s.end(); ++it)
    if (it->is_primitive() && !it->is_null()) out.emplace_back(it.key(), *it);
  return out;
}

std::string csv_cell(const ojson& v) {
  if (v.is_null()) return "";
  std::string s = v.is_string() ? v.get<std::string>() : v.dump();
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, ',')) {
    cur.erase(0, cur.find_first_not_of(" \t"));
    cur.erase(cur.find_last_not_of(" \t") + 1);
    out.push_back(cur);
  }
  return out;
}

struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<ojson>> rows;
};

Table member_table(const CampaignRecord& c, const std::vector<RunRecord>& members) {
  Table t;
  const json params = parse_or(c.parameters, json::array());
  const bool two_stages = parse_or(c.kinds, json::object()).contains("then");
  t.columns = {"id", "stage", "kind", "state", "seed"};
  for (const auto& p : params) t.columns.push_back(p.get<std::string>());
  if (two_stages) t.columns.push_back("sample_run");
  t.columns.push_back("error");
  const std::size_t fixed = t.columns.size();
  std::map<std::string, std::size_t> at;
  for (std::size_t k = 0; k < t.columns.size(); ++k) at[t.columns[k]] = k;
  std::vector<std::vector<std::pair<std::string, ojson>>> sums;
  for (const RunRecord& r : members) {
    sums.push_back(summary_scalars(r));
    for (const auto& [key, v] : sums.back())
      if (!at.count(key)) {  // a summary key named like a fixed column (kind) is that column
        at[key] = t.columns.size();
        t.columns.push_back(key);
      }
  }
  for (std::size_t i = 0; i < members.size(); ++i) {
    const RunRecord& r = members[i];
    const json m = member_of(r);
    std::vector<ojson> row(t.columns.size());
    row[0] = r.id;
    row[1] = m.value("stage", "base");
    row[2] = r.kind;
    row[3] = r.state;
    row[4] = ojson::parse(m.value("seed", json(nullptr)).dump());
    const json point = m.value("point", json::object());
    for (std::size_t k = 0; k < params.size(); ++k) {
      const std::string name = params[k].get<std::string>();
      if (point.contains(name)) row[5 + k] = ojson::parse(point[name].dump());
    }
    if (two_stages && r.sample_run) row[at["sample_run"]] = *r.sample_run;
    if (r.error) row[at["error"]] = first_line(r.error);
    for (const auto& [key, v] : sums[i])
      if (at[key] >= fixed) row[at[key]] = v;
    t.rows.push_back(std::move(row));
  }
  return t;
}

// Members grouped by stage and parameter point: base groups first, each in the order of
// its first member.
struct Group {
  std::string stage, kind;
  json point;
  std::vector<const RunRecord*> members;
};

std::vector<Group> groups_of(const std::vector<RunRecord>& members) {
  std::vector<Group> out;
  for (const char* stage : {"base", "then"}) {
    std::map<std::string, std::size_t> index;
    for (const RunRecord& r : members) {
      if (stage_of(r) != stage) continue;
      const json point = member_of(r).value("point", json::object());
      const std::string key = point.dump();
      auto it = index.find(key);
      if (it == index.end()) {
        it = index.emplace(key, out.size()).first;
        out.push_back({stage, r.kind, point, {}});
      }
      out[it->second].members.push_back(&r);
    }
  }
  return out;
}

ojson stats_json(const CampaignRecord& c, const std::vector<RunRecord>& members) {
  ojson out = {{"campaign", c.id},
               {"parameters", ojson::parse(c.parameters)},
               {"std", "sample standard deviation (divisor n - 1); null when fewer than 2 values"},
               {"note", "per stage and parameter point, over the succeeded members only: count is the number of "
                        "succeeded members with a finite value of the field; failed and canceled members are "
                        "counted apart and never averaged"},
               {"groups", ojson::array()}};
  for (const Group& g : groups_of(members)) {
    ojson grp = {{"stage", g.stage}, {"kind", g.kind}, {"point", ojson::parse(g.point.dump())}};
    std::int64_t succeeded = 0, failed = 0, canceled = 0, unfinished = 0;
    ojson failed_ids = ojson::array(), seeds = ojson::array();
    std::vector<std::string> fields;
    std::map<std::string, std::vector<double>> values;
    for (const RunRecord* r : g.members) {
      seeds.push_back(ojson::parse(member_of(*r).value("seed", json(nullptr)).dump()));
      if (r->state == "failed") {
        ++failed;
        failed_ids.push_back(r->id);
      } else if (r->state == "canceled") {
        ++canceled;
      } else if (r->state != "succeeded") {
        ++unfinished;
      }
      if (r->state != "succeeded") continue;
      ++succeeded;
      for (const auto& [key, v] : summary_scalars(*r)) {
        if (!v.is_number()) continue;
        auto [it, fresh] = values.emplace(key, std::vector<double>{});
        if (fresh) fields.push_back(key);
        it->second.push_back(v.get<double>());
      }
    }
    grp["members"] = g.members.size();
    grp["seeds"] = seeds;
    grp["succeeded"] = succeeded;
    grp["failed"] = failed;
    grp["canceled"] = canceled;
    grp["unfinished"] = unfinished;
    grp["failed_members"] = failed_ids;
    ojson f = ojson::object();
    for (const std::string& key : fields) f[key] = describe(values[key]);
    grp["fields"] = f;
    out["groups"].push_back(std::move(grp));
  }
  return out;
}

double parse_number(const std::string& text) {
  if (text.empty() || text == "null") return std::numeric_limits<double>::quiet_NaN();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  return end == text.c_str() ? std::numeric_limits<double>::quiet_NaN() : v;
}

int int_param(const httplib::Request& req, const char* name, int def, int lo, int hi) {
  if (!req.has_param(name)) return def;
  const std::string v = req.get_param_value(name);
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end || x < lo || x > hi)
    throw HttpError(400, std::string(name) + " must be a whole number from " + std::to_string(lo) + " to " +
                             std::to_string(hi) + " (got '" + v + "')");
  return static_cast<int>(x);
}

void send_body(httplib::Response& res, int status, const std::string& body) {
  res.status = status;
  res.set_content(body, "application/json");
}

// ---- the routes -----------------------------------------------------------------------------

struct Service {
  Store& store;
  Executor& exec;
  EventHub& hub;
  const ServerConfig& cfg;
  std::function<RunRecord(const json&, const Caller&, const std::string&)> prepare;

  CampaignRecord visible(const Caller& caller, const std::string& id) {
    std::optional<CampaignRecord> c;
    if (looks_like_run_id(id)) c = store.get_campaign(id);
    if (!c || !caller.may_see(c->owner)) throw HttpError(404, "no campaign with id '" + id + "'");
    return *c;
  }

  void submit(const std::string& body, const std::string& content_type, const Caller& caller, httplib::Response& res);
  void list(const httplib::Request& req, const Caller& caller, httplib::Response& res);
  void cancel(const CampaignRecord& c, httplib::Response& res);
  void remove(const CampaignRecord& c, httplib::Response& res);
  void table(const CampaignRecord& c, const httplib::Request& req, httplib::Response& res);
  void history(const CampaignRecord& c, const httplib::Request& req, httplib::Response& res);
};

void Service::submit(const std::string& body, const std::string& content_type, const Caller& caller,
                     httplib::Response& res) {
  std::string t = content_type.substr(0, content_type.find(';'));
  t.erase(t.find_last_not_of(" \t") + 1);
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char ch) { return std::tolower(ch); });
  if (t != "application/json" && !(t.rfind("application/", 0) == 0 && t.size() > 5 && t.compare(t.size() - 5, 5, "+json") == 0))
    throw HttpError(415, "a campaign must be sent as application/json (got " +
                             (content_type.empty() ? std::string("no Content-Type") : "'" + content_type + "'") + ")");
  json doc;
  try {
    doc = json::parse(body);
  } catch (const json::parse_error& e) {
    throw HttpError(400, std::string("the body is not JSON: ") + e.what());
  }
  const Plan plan = parse_request(doc, static_cast<std::size_t>(cfg.max_campaign_members));
  const std::size_t n = plan.members();
  if (n > static_cast<std::size_t>(cfg.max_queued_per_user))
    throw HttpError(422, "the campaign exceeds a limit of this server",
                    json::array({error(plan.vary.empty() ? "/seeds" : "/vary",
                                       std::to_string(n) + " members, but at most " +
                                           std::to_string(cfg.max_queued_per_user) +
                                           " runs may be queued or running per user on this server "
                                           "(--max-queued-per-user): the campaign could never be queued whole")}));

  CampaignRecord c;
  c.id = new_run_id();
  c.owner = caller.owner;
  c.name = plan.name;
  c.request = doc.dump();
  json params = json::array();
  for (const Vary& v : plan.vary) params.push_back(v.pointer);
  c.parameters = params.dump();
  c.seeds = json(plan.seeds).dump();
  json kinds = {{"base", plan.base_kind}};
  if (!plan.then.is_null()) kinds["then"] = plan.then_kind;
  c.kinds = kinds.dump();
  c.created_at = now_rfc3339();

  // Every member is made and validated before anything is stored (all or nothing).
  // A name that is not a string is the member's validation error, not ours.
  auto name_of = [](const json& spec) {
    return spec.contains("name") && spec["name"].is_string() ? spec["name"].get<std::string>() : std::string();
  };
  const std::string prefix = !plan.name.empty()         ? plan.name
                             : !name_of(plan.base).empty() ? name_of(plan.base)
                                                           : "campaign " + c.id.substr(0, 8);
  std::vector<RunRecord> members;
  json errors = json::array();
  std::set<std::string> seen;  // (pointer, message) reported once
  std::size_t problems = 0;
  const std::size_t nseeds = std::max<std::size_t>(1, plan.seeds.size());
  for (std::size_t pt = 0; pt < plan.points; ++pt) {
    std::vector<std::size_t> idx(plan.vary.size());
    for (std::size_t k = plan.vary.size(), rest = pt; k-- > 0;) {
      idx[k] = rest % plan.vary[k].values.size();
      rest /= plan.vary[k].values.size();
    }
    json point = json::object();
    for (std::size_t k = 0; k < plan.vary.size(); ++k) point[plan.vary[k].pointer] = plan.vary[k].values[idx[k]];
    for (std::size_t si = 0; si < nseeds; ++si) {
      const std::optional<std::int64_t> seed =
          plan.seeds.empty() ? std::nullopt : std::optional<std::int64_t>(plan.seeds[si]);
      const std::string label = point_label(plan, idx, seed);
      const std::size_t index = pt * nseeds + si;
      auto make = [&](const std::string& stage, json spec, const std::string& pending) -> std::optional<RunRecord> {
        try {
          RunRecord r = prepare(spec, caller, pending);
          r.campaign = c.id;
          json seed_value = seed ? json(*seed) : parse_or(r.spec, json::object()).value("seed", json(nullptr));
          r.campaign_member = json({{"stage", stage}, {"index", index}, {"point", point}, {"seed", seed_value}}).dump();
          return r;
        } catch (const HttpError& e) {
          if (e.status() != 422 || !e.errors().is_array()) throw;
          for (const json& err : e.errors()) {
            const std::string sp = err.value("pointer", std::string());
            const std::string msg = err.value("message", std::string());
            const std::string rp = request_pointer(plan, stage, sp, idx, si);
            ++problems;
            if (!seen.insert(rp + "\n" + msg).second || errors.size() >= kMaxErrors) continue;
            errors.push_back({{"pointer", rp},
                              {"spec_pointer", sp},
                              {"stage", stage},
                              {"member", index},
                              {"point", point},
                              {"seed", seed ? json(*seed) : json(nullptr)},
                              {"message", stage + " member " + std::to_string(index) +
                                              (label.empty() ? "" : " (" + label + ")") + ", " +
                                              (sp.empty() ? "the spec" : sp) + ": " + msg}});
          }
          return std::nullopt;
        }
      };
      json spec = plan.base;
      try {
        for (std::size_t k = 0; k < plan.vary.size(); ++k)
          spec[json::json_pointer(plan.vary[k].pointer)] = plan.vary[k].values[idx[k]];
      } catch (const json::exception& e) {
        throw invalid(json::array({error("/vary", std::string("a value cannot be set in base: ") + e.what())}));
      }
      if (seed) spec["seed"] = *seed;
      spec["name"] = prefix + (label.empty() ? "" : " [" + label + "]");
      auto parent = make("base", spec, "");
      if (parent) members.push_back(*parent);
      if (plan.then.is_null()) continue;
      json child = plan.then;
      // A placeholder id when the parent is invalid: the child's own errors still show.
      const std::string parent_id = parent ? parent->id : new_run_id();
      json sample = {{"run", parent_id}};
      if (plan.then.contains("oedometer") && plan.then["oedometer"].is_object() &&
          plan.then["oedometer"].contains("sample") && plan.then["oedometer"]["sample"].is_object() &&
          plan.then["oedometer"]["sample"].contains("accept_unsettled"))
        sample["accept_unsettled"] = plan.then["oedometer"]["sample"]["accept_unsettled"];
      child["oedometer"]["sample"] = sample;
      if (seed) child["seed"] = *seed;
      const std::string then_prefix = name_of(plan.then).empty() ? prefix : name_of(plan.then);
      child["name"] = then_prefix + (label.empty() ? "" : " [" + label + "]");
      if (auto r = make("then", child, parent_id); r && parent) members.push_back(*r);
    }
  }
  if (!errors.empty())
    throw HttpError(422, "the campaign is not valid: " + std::to_string(problems) + " problem(s) in its members" +
                             (errors.size() < problems ? " (each distinct one listed once)" : ""),
                    errors);

  const std::int64_t queued = store.count_unfinished(caller.owner);
  bool stored = false;
  try {
    stored = store.insert_campaign(c, members, cfg.max_queued_per_user);
  } catch (const SampleGone& e) {
    // A base oedometer's sample run deleted since it was checked.
    throw HttpError(422, "the campaign is not valid",
                    json::array({{{"pointer", "/base/oedometer/sample/run"}, {"message", e.what()}}}));
  }
  if (!stored)
    throw HttpError(429, "'" + caller.owner + "' has " + std::to_string(queued) +
                             " runs queued or running; the campaign's " + std::to_string(members.size()) +
                             " members would pass the limit of " + std::to_string(cfg.max_queued_per_user) +
                             " (--max-queued-per-user): wait for some to finish")
        .header("Retry-After", "60");
  for (const RunRecord& r : members) hub.publish(r.id, "state", json({{"id", r.id}, {"state", r.state}}).dump());
  exec.notify();
  res.set_header("Location", "/campaigns/" + c.id);
  send_body(res, 201, campaign_json(c, members, true).dump());
}

void Service::list(const httplib::Request& req, const Caller& caller, httplib::Response& res) {
  const int limit = int_param(req, "limit", 50, 1, 1000);
  std::optional<std::int64_t> before;
  if (req.has_param("page_token")) {
    const std::string t = req.get_param_value("page_token");
    char* end = nullptr;
    const long long v = std::strtoll(t.c_str(), &end, 10);
    if (t.empty() || *end || v < 1) throw HttpError(400, "page_token '" + t + "' is not one this server gave");
    before = v;
  }
  auto rows = store.list_campaigns(caller.admin ? std::nullopt : std::optional<std::string>(caller.owner), limit, before);
  const bool more = static_cast<int>(rows.size()) > limit;
  if (more) rows.resize(static_cast<std::size_t>(limit));
  json out = {{"campaigns", json::array()}, {"next_page_token", nullptr}};
  for (const auto& c : rows) out["campaigns"].push_back(campaign_json(c, store.campaign_runs(c.id), false));
  if (more) out["next_page_token"] = std::to_string(rows.back().seq);
  send_body(res, 200, out.dump());
}

void Service::cancel(const CampaignRecord& c, httplib::Response& res) {
  auto members = store.campaign_runs(c.id);
  // Second-stage members first: canceling a first-stage member first would let its
  // waiting child be failed ("sample run ... was canceled") before its own cancel.
  std::stable_sort(members.begin(), members.end(),
                   [](const RunRecord& a, const RunRecord& b) { return stage_of(a) == "then" && stage_of(b) != "then"; });
  bool any = false, signalled = false;
  for (const RunRecord& r : members) {
    if (is_final_state(r.state)) continue;
    if (!any) store.mark_campaign_canceled(c.id, now_rfc3339());
    any = true;
    const CancelResult cr = exec.cancel(r.id);
    signalled = signalled || cr == CancelResult::canceling;
  }
  if (!any) throw HttpError(409, "campaign " + c.id + " has finished already: every member has ended");
  json j = campaign_json(*store.get_campaign(c.id), store.campaign_runs(c.id), true);
  j["cancel_requested"] = true;
  send_body(res, signalled ? 202 : 200, j.dump());
}

void Service::remove(const CampaignRecord& c, httplib::Response& res) {
  const auto members = store.campaign_runs(c.id);
  std::set<std::string> mine;
  for (const RunRecord& r : members) mine.insert(r.id);
  for (const RunRecord& r : members) {
    if (!is_final_state(r.state))
      throw HttpError(409, "campaign " + c.id + " has members queued or running (" + r.id + " is " + r.state +
                               "): cancel it first, only a finished campaign can be deleted");
  }
  for (const RunRecord& r : members)
    if (r.kind == "deposition" && store.sample_in_use(r.id))
      throw HttpError(409, "member " + r.id + " is the sample of a queued or running run outside the campaign");
  // The rows first: a crash between the two leaves orphan folders, never a run whose
  // files are gone.
  if (!store.delete_campaign(c.id)) throw HttpError(409, "campaign " + c.id + " changed while it was being deleted: try again");
  for (const RunRecord& r : members) {
    std::error_code ec;
    fs::remove_all(exec.run_dir(r.id), ec);
  }
  res.status = 204;
}

void Service::table(const CampaignRecord& c, const httplib::Request& req, httplib::Response& res) {
  const std::string format = req.has_param("format") ? req.get_param_value("format") : "json";
  if (format != "json" && format != "csv") throw HttpError(400, "format must be json or csv (got '" + format + "')");
  const Table t = member_table(c, store.campaign_runs(c.id));
  std::vector<std::size_t> pick;
  if (req.has_param("columns") && !req.get_param_value("columns").empty()) {
    std::vector<std::string> unknown;
    for (const std::string& name : split_list(req.get_param_value("columns"))) {
      const auto it = std::find(t.columns.begin(), t.columns.end(), name);
      if (it == t.columns.end()) unknown.push_back(name);
      else pick.push_back(static_cast<std::size_t>(it - t.columns.begin()));
    }
    if (!unknown.empty())
      throw HttpError(400, "unknown column(s) " + json(unknown).dump() + "; this campaign's table has " + json(t.columns).dump());
  } else {
    for (std::size_t k = 0; k < t.columns.size(); ++k) pick.push_back(k);
  }
  if (format == "json") {
    ojson out = {{"columns", ojson::array()}, {"rows", ojson::array()}};
    for (std::size_t k : pick) out["columns"].push_back(t.columns[k]);
    for (const auto& row : t.rows) {
      ojson r = ojson::array();
      for (std::size_t k : pick) r.push_back(row[k]);
      out["rows"].push_back(std::move(r));
    }
    send_body(res, 200, out.dump());
    return;
  }
  std::string out;
  for (std::size_t k = 0; k < pick.size(); ++k) out.append(k ? "," : "").append(csv_cell(t.columns[pick[k]]));
  out += "\n";
  for (const auto& row : t.rows) {
    for (std::size_t k = 0; k < pick.size(); ++k) out.append(k ? "," : "").append(csv_cell(row[pick[k]]));
    out += "\n";
  }
  res.set_header("Content-Disposition", "inline; filename=\"" + c.id + "-table.csv\"");
  res.set_content(out, "text/csv; charset=utf-8");
}

void Service::history(const CampaignRecord& c, const httplib::Request& req, httplib::Response& res) {
  if (!req.has_param("column") || req.get_param_value("column").empty())
    throw HttpError(400, "column is required: the history column to average, e.g. column=axial_stress");
  const std::string column = req.get_param_value("column");
  const std::string xname = req.has_param("x") && !req.get_param_value("x").empty() ? req.get_param_value("x") : "time";
  const json kinds = parse_or(c.kinds, json::object());
  const std::string stage = req.has_param("stage") ? req.get_param_value("stage") : kinds.contains("then") ? "then" : "base";
  if (!kinds.contains(stage))
    throw HttpError(400, "stage must be " + std::string(kinds.contains("then") ? "base or then" : "base") +
                             " for this campaign (got '" + stage + "')");
  const int npoints = int_param(req, "points", 101, 2, 2001);
  const std::string kind = kinds[stage].get<std::string>();

  const auto members = store.campaign_runs(c.id);
  struct Curve {
    const RunRecord* run;
    std::vector<double> x, y;
  };
  std::vector<Curve> curves;
  std::set<std::string> have;  // the columns of the stage's succeeded members
  for (const RunRecord& r : members) {
    if (stage_of(r) != stage || r.state != "succeeded") continue;
    const auto cols = parse_or(r.history_columns, json::array()).get<std::vector<std::string>>();
    have.insert(cols.begin(), cols.end());
    const auto xi = std::find(cols.begin(), cols.end(), xname), yi = std::find(cols.begin(), cols.end(), column);
    Curve cv{&r, {}, {}};
    if (xi != cols.end() && yi != cols.end()) {
      const std::size_t xk = static_cast<std::size_t>(xi - cols.begin()), yk = static_cast<std::size_t>(yi - cols.begin());
      store.for_each_history_row(r.id, [&](const std::string& data) {
        const auto v = split_row(data);
        cv.x.push_back(xk < v.size() ? parse_number(v[xk]) : std::nan(""));
        cv.y.push_back(yk < v.size() ? parse_number(v[yk]) : std::nan(""));
      });
    }
    curves.push_back(std::move(cv));
  }
  if (have.empty())
    for (const auto& col : contract_columns(kind)) have.insert(col);
  for (const std::string& name : {xname, column})
    if (!have.count(name))
      throw HttpError(400, "unknown history column '" + name + "' for the " + stage + " stage (" + kind +
                               " runs); its columns are " + json(have).dump());

  // One grid for every member: from the smallest first x to the largest last x of the
  // members' curves (x increasing along each), npoints evenly spaced.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Curve& cv : curves) {
    double last = -std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < cv.x.size(); ++k) {
      if (!std::isfinite(cv.x[k]) || !std::isfinite(cv.y[k]) || !(cv.x[k] > last)) continue;
      lo = std::min(lo, cv.x[k]);
      hi = std::max(hi, cv.x[k]);
      last = cv.x[k];
    }
  }
  std::vector<double> grid;
  if (lo <= hi) {
    const int n = hi > lo ? npoints : 1;
    for (int k = 0; k < n; ++k) grid.push_back(k == n - 1 ? hi : lo + (hi - lo) * k / (n - 1));
  }
  auto number = [](std::optional<double> v) { return v && std::isfinite(*v) ? ojson(*v) : ojson(nullptr); };
  ojson out = {{"campaign", c.id},
               {"stage", stage},
               {"kind", kind},
               {"x", xname},
               {"column", column},
               {"std", "sample standard deviation (divisor n - 1) over the members that reach the grid point; "
                       "null when fewer than 2 do"},
               {"grid",
                {{"points", grid.size()},
                 {"from", grid.empty() ? ojson(nullptr) : ojson(lo)},
                 {"to", grid.empty() ? ojson(nullptr) : ojson(hi)},
                 {"rule", "evenly spaced from the smallest first x to the largest last x of the succeeded members' "
                          "curves; each curve is interpolated linearly between its rows and has no value (null) "
                          "outside its own x range: it is never extrapolated, and count says how many members "
                          "each mean is over"}}},
               {"x_values", ojson::array()},
               {"groups", ojson::array()}};
  for (double g : grid) out["x_values"].push_back(g);
  for (const Group& g : groups_of(members)) {
    if (g.stage != stage) continue;
    ojson grp = {{"point", ojson::parse(g.point.dump())}, {"members", ojson::array()}};
    std::vector<std::vector<double>> at(grid.size());
    for (const Curve& cv : curves) {
      if (std::find(g.members.begin(), g.members.end(), cv.run) == g.members.end()) continue;
      const auto vals = resample(cv.x, cv.y, grid);
      ojson v = ojson::array();
      for (std::size_t k = 0; k < grid.size(); ++k) {
        v.push_back(number(vals[k]));
        if (vals[k] && std::isfinite(*vals[k])) at[k].push_back(*vals[k]);
      }
      grp["members"].push_back({{"id", cv.run->id},
                                {"seed", ojson::parse(member_of(*cv.run).value("seed", json(nullptr)).dump())},
                                {"values", v}});
    }
    ojson count = ojson::array(), mean = ojson::array(), sd = ojson::array();
    for (const auto& vs : at) {
      const ojson d = describe(vs);
      count.push_back(vs.size());
      mean.push_back(d["mean"].is_null() ? ojson(nullptr) : ojson(d["mean"].get<double>()));
      sd.push_back(d["std"].is_null() ? ojson(nullptr) : ojson(d["std"].get<double>()));
    }
    grp["count"] = count;
    grp["mean"] = mean;
    grp["std"] = sd;
    out["groups"].push_back(std::move(grp));
  }
  send_body(res, 200, out.dump());
}

}  // namespace

void add_campaign_routes(HttpApi& api) {
  using Ctx = HttpApi::Ctx;
  auto svc = std::make_shared<Service>(Service{
      api.store_, api.exec_, api.hub_, api.cfg_,
      [&api](const json& doc, const Caller& caller, const std::string& pending) {
        return api.prepare_run(doc, caller, pending);
      }});
  const std::string id = "/campaigns/([^/]+)";
  api.route("POST", "/campaigns", [&api, svc](Ctx& c) {
    const std::string body = api.read_body(c);
    api.check_disk_quota(c.caller.owner);
    svc->submit(body, c.req.get_header_value("Content-Type"), c.caller, c.res);
  });
  api.route("GET", "/campaigns", [svc](Ctx& c) { svc->list(c.req, c.caller, c.res); });
  api.route("GET", id, [svc](Ctx& c) {
    const CampaignRecord k = svc->visible(c.caller, c.match[1]);
    send_body(c.res, 200, campaign_json(k, svc->store.campaign_runs(k.id), true).dump());
  });
  api.route("DELETE", id, [svc](Ctx& c) { svc->remove(svc->visible(c.caller, c.match[1]), c.res); });
  api.route("POST", id + "/cancel", [svc](Ctx& c) { svc->cancel(svc->visible(c.caller, c.match[1]), c.res); });
  api.route("GET", id + "/table", [svc](Ctx& c) { svc->table(svc->visible(c.caller, c.match[1]), c.req, c.res); });
  api.route("GET", id + "/stats", [svc](Ctx& c) {
    const CampaignRecord k = svc->visible(c.caller, c.match[1]);
    send_body(c.res, 200, stats_json(k, svc->store.campaign_runs(k.id)).dump());
  });
  api.route("GET", id + "/history", [svc](Ctx& c) { svc->history(svc->visible(c.caller, c.match[1]), c.req, c.res); });
}

}  // namespace tube::server
