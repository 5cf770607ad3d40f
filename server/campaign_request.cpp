#include "campaign_request.hpp"

#include <limits>
#include <map>
#include <set>

#include "spec/parse.hpp"
#include "spec/schema_store.hpp"

namespace tube::server::campaign {

using nlohmann::json;

namespace {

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

std::string value_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

}  // namespace

json error(const std::string& pointer, const std::string& message) {
  return {{"pointer", pointer}, {"message", message}};
}

HttpError invalid(json errors, const std::string& what) {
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
      if (!takes_sample(p.then_kind))
        errors.push_back(error("/then/kind", "must be \"oedometer\": the second stage runs on each first-stage "
                                             "member's result, and the oedometer is the kind that reads one"));
      else if (!p.base_kind.empty() && !makes_sample(p.base_kind))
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

std::string point_label(const Plan& p, const std::vector<std::size_t>& idx, std::optional<std::int64_t> seed) {
  std::string out;
  for (std::size_t k = 0; k < p.vary.size(); ++k)
    out += (out.empty() ? "" : ", ") + p.vary[k].pointer.substr(1) + "=" + value_text(p.vary[k].values[idx[k]]);
  if (seed) out += (out.empty() ? "" : ", ") + std::string("seed=") + std::to_string(*seed);
  return out;
}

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

}  // namespace tube::server::campaign
