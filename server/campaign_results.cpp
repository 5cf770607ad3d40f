#include "campaign_results.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include "campaign_json.hpp"
#include "campaign_math.hpp"
#include "history_rows.hpp"
#include "problem.hpp"

namespace tube::server::campaign {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

namespace {

// A value of the (unordered) run JSON in an ordered answer.
ojson ordered(const json& v) { return ojson::parse(v.dump()); }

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

double parse_number(const std::string& text) {
  if (text.empty() || text == "null") return std::numeric_limits<double>::quiet_NaN();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  return end == text.c_str() ? std::numeric_limits<double>::quiet_NaN() : v;
}

}  // namespace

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
    row[4] = ordered(m.value("seed", json(nullptr)));
    const json point = m.value("point", json::object());
    for (std::size_t k = 0; k < params.size(); ++k) {
      const std::string name = params[k].get<std::string>();
      if (point.contains(name)) row[5 + k] = ordered(point[name]);
    }
    if (two_stages && r.sample_run) row[at["sample_run"]] = *r.sample_run;
    if (r.error) row[at["error"]] = first_line(r.error);
    for (const auto& [key, v] : sums[i])
      if (at[key] >= fixed) row[at[key]] = v;
    t.rows.push_back(std::move(row));
  }
  return t;
}

ojson table_json(const Table& t, const std::vector<std::size_t>& pick) {
  ojson out = {{"columns", ojson::array()}, {"rows", ojson::array()}};
  for (std::size_t k : pick) out["columns"].push_back(t.columns[k]);
  for (const auto& row : t.rows) {
    ojson r = ojson::array();
    for (std::size_t k : pick) r.push_back(row[k]);
    out["rows"].push_back(std::move(r));
  }
  return out;
}

std::string table_csv(const Table& t, const std::vector<std::size_t>& pick) {
  std::string out;
  for (std::size_t k = 0; k < pick.size(); ++k) out.append(k ? "," : "").append(csv_cell(t.columns[pick[k]]));
  out += "\n";
  for (const auto& row : t.rows) {
    for (std::size_t k = 0; k < pick.size(); ++k) out.append(k ? "," : "").append(csv_cell(row[pick[k]]));
    out += "\n";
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
    ojson grp = {{"stage", g.stage}, {"kind", g.kind}, {"point", ordered(g.point)}};
    std::int64_t succeeded = 0, failed = 0, canceled = 0, unfinished = 0;
    ojson failed_ids = ojson::array(), seeds = ojson::array();
    std::vector<std::string> fields;
    std::map<std::string, std::vector<double>> values;
    for (const RunRecord* r : g.members) {
      seeds.push_back(ordered(member_of(*r).value("seed", json(nullptr))));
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

ojson history_json(const CampaignRecord& c, const std::vector<RunRecord>& members, const HistoryQuery& q,
                   Store& store) {
  const std::string& stage = q.stage;
  const std::string& kind = q.kind;
  const std::string& xname = q.x;
  const std::string& column = q.column;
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
    for (const auto& col : kind_columns(kind)) have.insert(col);
  for (const std::string& name : {xname, column})
    if (!have.count(name))
      throw HttpError(400, "unknown history column '" + name + "' for the " + stage + " stage (" + kind +
                               " runs); its columns are " + json(have).dump());

  // One grid for every member: from the smallest first x to the largest last x of the
  // members' curves (x increasing along each), q.points evenly spaced.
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
    const int n = hi > lo ? q.points : 1;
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
    ojson grp = {{"point", ordered(g.point)}, {"members", ojson::array()}};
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
                                {"seed", ordered(member_of(*cv.run).value("seed", json(nullptr)))},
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
  return out;
}

}  // namespace tube::server::campaign

