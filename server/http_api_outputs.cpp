// What a run gives back (DESIGN.md section 6): its history (JSON or CSV), its events
// (Server-Sent Events), its result files and its log.
#include "http_api.hpp"

#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>

#include "history_rows.hpp"
#include "http_request.hpp"
#include "problem.hpp"
#include "quantities.hpp"

namespace tube::server {

namespace fs = std::filesystem;
using nlohmann::json;

void HttpApi::history(Ctx& c) {
  check_params(c.req, {"columns", "format", "units"});
  const RunRecord r = visible_run(c, c.match[1]);
  std::vector<std::string> cols = json::parse(r.history_columns).get<std::vector<std::string>>();
  const bool known = !cols.empty();
  if (!known) cols = kind_columns(r.kind);
  std::string format = c.req.has_param("format") ? c.req.get_param_value("format") : "json";
  if (format != "json" && format != "csv")
    throw HttpError(400, "format must be json or csv (got '" + format + "')");
  // CSV headers carry each column's unit, "axial_stress [Pa]" (schemas/quantities.json);
  // units=none gives the bare names of older servers, for scripts that match them.
  const std::string units = c.req.has_param("units") ? c.req.get_param_value("units") : "header";
  if (units != "header" && units != "none")
    throw HttpError(400, "units must be header or none (got '" + units + "')");
  std::vector<std::size_t> pick;
  std::vector<std::string> names;
  if (const auto wanted = list_param(c.req, "columns"); !wanted.empty()) {
    std::vector<std::string> unknown;
    for (const std::string& name : wanted) {
      const auto it = std::find(cols.begin(), cols.end(), name);
      if (it == cols.end()) {
        unknown.push_back(name);
        continue;
      }
      pick.push_back(static_cast<std::size_t>(it - cols.begin()));
      names.push_back(name);
    }
    if (!unknown.empty())
      throw HttpError(400, "unknown history column(s) " + json(unknown).dump() + " for this " + r.kind +
                               " run; its columns are " + json(cols).dump());
  } else {
    for (std::size_t k = 0; k < cols.size(); ++k) pick.push_back(k);
    names = cols;
  }
  std::string out;
  const bool all = names == cols;
  if (format == "json") {
    json unit_list = json::array();
    for (const std::string& n : names) {
      const Quantity* q = history_quantity(n);
      unit_list.push_back(q && q->unit ? json(q->unit) : json(nullptr));
    }
    out = "{\"columns\":" + json(names).dump() + ",\"units\":" + unit_list.dump() + ",\"rows\":[";
    bool first = true;
    store_.for_each_history_row(r.id, [&](const std::string& data) {
      if (!first) out += ',';
      first = false;
      if (all && known) {
        out += data;  // stored as the JSON array of every column already
        return;
      }
      const auto v = split_row(data);
      out += '[';
      for (std::size_t k = 0; k < pick.size(); ++k) {
        if (k) out += ',';
        out += pick[k] < v.size() ? v[pick[k]] : "null";
      }
      out += ']';
    });
    out += "]}";
    c.res.set_content(out, "application/json");
  } else {
    for (std::size_t k = 0; k < names.size(); ++k) {
      out += (k ? "," : "") + names[k];
      const Quantity* q = history_quantity(names[k]);
      if (units == "header" && q && q->unit) out += std::string(" [") + q->unit + "]";
    }
    out += "\n";
    store_.for_each_history_row(r.id, [&](const std::string& data) {
      const auto v = split_row(data);
      for (std::size_t k = 0; k < pick.size(); ++k) {
        if (k) out += ',';
        if (pick[k] < v.size() && v[pick[k]] != "null") out += v[pick[k]];
      }
      out += '\n';
    });
    c.res.set_header("Content-Disposition", "inline; filename=\"" + r.id + "-history.csv\"");
    c.res.set_content(out, "text/csv; charset=utf-8");
  }
}

void HttpApi::events(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  struct Cursor {
    std::uint64_t seq = 0;
    std::chrono::steady_clock::time_point last_check = std::chrono::steady_clock::now();
  };
  auto cur = std::make_shared<Cursor>();
  cur->seq = hub_.current_seq();  // before the store is read: nothing is missed
  const std::string id = r.id;
  auto state_event = [](const RunRecord& rr) {
    json j = {{"id", rr.id}, {"state", rr.state}, {"progress", rr.progress}};
    if (rr.error) j["error"] = *rr.error;
    return "event: state\ndata: " + j.dump() + "\n\n";
  };
  event_stream(
      c,
      [this, id, state_event](bool* end) -> std::string {
        const auto now = store_.get_run(id);
        if (!now) {
          *end = true;
          return {};
        }
        std::string first = "retry: 3000\n\n";
        if (now->progress_detail) first += "event: progress\ndata: " + *now->progress_detail + "\n\n";
        first += state_event(*now);  // last: a final state ends the stream
        *end = is_final_state(now->state);
        return first;
      },
      [this, cur, id, state_event](bool* end) {
        std::string out;
        for (const HubMessage& m : hub_.wait(id, cur->seq, std::chrono::milliseconds(500))) {
          cur->seq = m.seq;
          out += "id: " + std::to_string(m.seq) + "\nevent: " + m.event + "\ndata: " + m.data + "\n\n";
          *end = *end || m.final;
        }
        // Safety net: a state reached while the hub did not see it (deleted run,
        // or a message dropped past kKeep) is read from the store now and then.
        if (!*end && std::chrono::steady_clock::now() - cur->last_check > std::chrono::seconds(5)) {
          cur->last_check = std::chrono::steady_clock::now();
          const auto now = store_.get_run(id);
          if (!now || is_final_state(now->state)) {
            if (now) out += state_event(*now);
            *end = true;
          }
        }
        return out;
      });
}

void HttpApi::result(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  const fs::path file = fs::path(exec_.run_dir(r.id)) / "result.h5";
  if (r.state != "succeeded" || !fs::exists(file))
    throw HttpError(404, "run " + r.id + " has no result file" +
                             (r.state == "succeeded" ? std::string(" (it is missing from the data folder)")
                                                     : " yet: it is " + r.state));
  auto in = std::make_shared<std::ifstream>(file, std::ios::binary);
  if (!*in) throw HttpError(500, "cannot open the result file of run " + r.id);
  const std::size_t size = fs::file_size(file);
  c.res.set_header("Content-Disposition", "attachment; filename=\"" + r.id + ".h5\"");
  c.res.set_content_provider(size, "application/x-hdf5",
                             [in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                               std::vector<char> buf(std::min<std::size_t>(length, 1 << 16));
                               in->seekg(static_cast<std::streamoff>(offset));
                               in->read(buf.data(), static_cast<std::streamsize>(buf.size()));
                               const auto got = static_cast<std::size_t>(in->gcount());
                               if (got == 0) return false;
                               return sink.write(buf.data(), got);
                             });
}

// result.xdmf (engine/io/xdmf.hpp) names its HDF5 file `result.h5`, as it lies
// in the run folder; this route serves it for the name GET .../result.h5 suggests
// (Content-Disposition "<id>.h5"), so that the two downloads open together.
void HttpApi::result_xdmf(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  const fs::path file = fs::path(exec_.run_dir(r.id)) / "result.xdmf";
  if (r.state != "succeeded" || !fs::exists(file))
    throw HttpError(404, "run " + r.id + " has no XDMF file" +
                             (r.state == "succeeded"
                                  ? std::string(" (missing from the data folder, or the run predates result.xdmf)")
                                  : " yet: it is " + r.state));
  std::ifstream in(file, std::ios::binary);
  if (!in) throw HttpError(500, "cannot open the XDMF file of run " + r.id);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string from = ">result.h5:/", to = ">" + r.id + ".h5:/";
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (std::size_t at = 0;;) {
    const std::size_t hit = text.find(from, at);
    out.append(text, at, hit == std::string::npos ? std::string::npos : hit - at);
    if (hit == std::string::npos) break;
    out += to;
    at = hit + from.size();
  }
  c.res.set_header("Content-Disposition", "attachment; filename=\"" + r.id + ".xdmf\"");
  c.res.set_content(out, "application/xml");
}

void HttpApi::log(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  std::ifstream in(fs::path(exec_.run_dir(r.id)) / "log", std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  c.res.set_content(text, "text/plain; charset=utf-8");
}

}  // namespace tube::server
