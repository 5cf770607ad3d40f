#include "web.hpp"

// Before httplib.h: it brings <resolv.h>, whose `_res` macro breaks Eigen (io/ uses it).
#include "io/recorded_breakage.hpp"
#include "io/hdf5.hpp"
#include "io/result_file.hpp"

#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <sstream>

#include "http_api.hpp"
#include "problem.hpp"

namespace tube::server {

namespace fs = std::filesystem;
using nlohmann::json;

std::string web_content_type(const std::string& name) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"},       {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},  {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},               {".map", "application/json"},
      {".svg", "image/svg+xml"},                   {".png", "image/png"},
      {".ico", "image/x-icon"},                    {".txt", "text/plain; charset=utf-8"},
      {".md", "text/plain; charset=utf-8"},        {".woff2", "font/woff2"}};
  const std::string base = fs::path(name).filename().string();
  if (base == "LICENSE" || base == "COPYING") return "text/plain; charset=utf-8";
  std::string ext = fs::path(name).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  const auto it = types.find(ext);
  return it == types.end() ? "application/octet-stream" : it->second;
}

bool web_path_is_safe(const std::string& rel) {
  if (rel.empty() || rel.front() == '/') return false;
  if (rel.find('\0') != std::string::npos || rel.find('\\') != std::string::npos) return false;
  std::size_t start = 0;
  while (true) {
    const std::size_t slash = rel.find('/', start);
    const std::string seg = rel.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
    if (seg.empty() || seg == "." || seg == "..") return false;
    if (slash == std::string::npos) return true;
    start = slash + 1;
  }
}

namespace {

// The serial HDF5 library is not thread-safe; the HTTP pool reads result files
// from many threads.
std::mutex& hdf5_mutex() {
  static std::mutex m;
  return m;
}

// Numbers as short text: float precision is all WebGL uses (positions to 1e-7
// relative), and it halves the size of a snapshot of 23k bodies.
void append_number(std::string& out, double v, int digits = 7) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  out += buf;
}

template <class T>
void append_ints(std::string& out, const std::vector<T>& v) {
  out += '[';
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (k) out += ',';
    out += std::to_string(v[k]);
  }
  out += ']';
}

struct WebRoot {
  fs::path dir;     // canonical when it exists
  bool ok = false;  // dir/index.html is there
};

WebRoot find_web_root(const std::string& configured) {
  WebRoot w;
  fs::path p = configured;
  if (p.empty()) {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    p = exe.parent_path().parent_path() / "share" / "tube-dem" / "web";
  }
  std::error_code ec;
  const fs::path canon = fs::canonical(p, ec);
  w.dir = ec ? fs::absolute(p) : canon;
  w.ok = !ec && fs::is_regular_file(w.dir / "index.html");
  return w;
}

// A static file of the web root: content type, validators, cache policy. The
// vendored libraries change only with the lock file: a day in the browser's cache;
// the app's own files are revalidated each time (cheap: 304 on the ETag).
void serve_file(const WebRoot& root, const std::string& rel, const httplib::Request& req, httplib::Response& res) {
  if (!root.ok)
    throw HttpError(503, "the web page is not installed on this server (its log at start names the folder it "
                         "looked in). Build with -DTUBE_SERVICE=ON (which needs npm: scripts/deps.sh) or "
                         "start dem-server with --web-root DIR; the REST API works without it (/openapi.json)");
  if (!web_path_is_safe(rel)) throw HttpError(404, "no such file: only files below the web root are served");
  std::error_code ec;
  const fs::path file = fs::weakly_canonical(root.dir / rel, ec);
  const std::string prefix = root.dir.string() + "/";
  if (ec || file.string().compare(0, prefix.size(), prefix) != 0 || !fs::is_regular_file(file, ec))
    throw HttpError(404, "no such file: /static/" + rel);
  const auto size = fs::file_size(file, ec);
  const auto mtime = fs::last_write_time(file, ec).time_since_epoch().count();
  char etag[64];
  std::snprintf(etag, sizeof etag, "\"%llx-%llx\"", static_cast<unsigned long long>(size),
                static_cast<unsigned long long>(mtime));
  const bool vendor = rel.rfind("vendor/", 0) == 0;
  res.set_header("Cache-Control", vendor ? "public, max-age=86400" : "no-cache");
  res.set_header("ETag", etag);
  res.set_header("X-Content-Type-Options", "nosniff");
  if (req.get_header_value("If-None-Match") == etag) {
    res.status = 304;
    return;
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) throw HttpError(500, "cannot read the web page's file " + rel);
  std::string body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  res.status = 200;
  res.set_content(std::move(body), web_content_type(file.string()));
}

// The result file of a run the caller may see, or 404 saying why there is none.
fs::path result_file(const RunRecord& r, const Executor& exec) {
  const fs::path file = fs::path(exec.run_dir(r.id)) / "result.h5";
  if (r.state != "succeeded" || !fs::exists(file))
    throw HttpError(404, "run " + r.id + " has no snapshots" +
                             (r.state == "succeeded" ? std::string(" (its result file is missing from the data folder)")
                                                     : " yet: they are read from its result file, written when it "
                                                       "succeeds (it is " +
                                                           r.state + ")"));
  return file;
}

template <class F>
auto with_result(const fs::path& file, F&& f) {
  std::lock_guard lock(hdf5_mutex());
  try {
    ResultReader reader(file.string());
    return f(reader);
  } catch (const HttpError&) {
    throw;
  } catch (const std::exception& e) {
    // The library's message names the file's path: the operator's to read, not the user's.
    std::cerr << "dem-server: cannot read " << file.string() << ": " << e.what() << "\n";
    throw HttpError(500, "cannot read the run's result file (the server's log says why)");
  }
}

std::string snapshot_list(const fs::path& file) {
  return with_result(file, [&](const ResultReader& reader) {
    const std::vector<int> idx = reader.snapshot_indices();
    const bool fin = reader.has_final();
    // Times from the group attributes only (reading every snapshot's arrays for a
    // list would read the whole file).
    const h5::File f = h5::File::open_read_only(file.string());
    std::string out = "{\"snapshots\":[";
    auto item = [&](const json& index, const h5::Group& g) {
      if (out.back() != '[') out += ',';
      out += "{\"index\":" + index.dump() + ",\"time\":";
      append_number(out, g.double_attribute("time"), 12);
      out += ",\"step\":" + std::to_string(g.int_attribute("step")) + "}";
    };
    if (!idx.empty()) {
      const h5::Group snaps = f.root().open_group("snapshots");
      for (int k : idx) {
        char name[16];
        std::snprintf(name, sizeof name, "%06d", k);
        item(k, snaps.open_group(name));
      }
    }
    if (fin) item("final", f.root().open_group("final"));
    out += "],\"bodies\":" + std::to_string(reader.bodies().mass.size()) + "}";
    return out;
  });
}

std::string snapshot_json(const fs::path& file, const std::string& which, const std::string& run_id) {
  return with_result(file, [&](const ResultReader& reader) {
    Snapshot s;
    json index;
    if (which == "final") {
      if (!reader.has_final()) throw HttpError(404, "run " + run_id + " has no final state in its result file");
      s = reader.final_state();
      index = "final";
    } else {
      const auto idx = reader.snapshot_indices();
      const bool digits = !which.empty() && which.size() <= 9 && which.find_first_not_of("0123456789") == std::string::npos;
      const int k = digits ? std::stoi(which) : -1;
      if (!digits || std::find(idx.begin(), idx.end(), k) == idx.end())
        throw HttpError(404, "run " + run_id + " has no snapshot '" + which + "': it has " +
                                 std::to_string(idx.size()) + " numbered snapshot(s)" +
                                 (idx.empty() ? "" : " (" + std::to_string(idx.front()) + " to " +
                                                         std::to_string(idx.back()) + ")") +
                                 (reader.has_final() ? " and 'final'" : "") + "; see /runs/" + run_id + "/snapshots");
      s = reader.snapshot(k);
      index = k;
    }
    // The engine's labels as recorded with the state (io/recorded_breakage.hpp).
    const RecordedBreakage b = recorded_breakage(s, reader.bonds());
    std::string out;
    out.reserve(s.position.size() * 120 + 256);
    out += "{\"index\":" + index.dump() + ",\"time\":";
    append_number(out, s.time, 12);
    out += ",\"step\":" + std::to_string(s.step) + ",\"bodies\":" + std::to_string(s.position.size());
    out += ",\"clusters\":" + std::to_string(b.clusters) + ",\"clusters_broken\":" + std::to_string(b.clusters_broken);
    out += ",\"position\":[";
    for (std::size_t k = 0; k < s.position.size(); ++k)
      for (int d = 0; d < 3; ++d) {
        if (k || d) out += ',';
        append_number(out, s.position[k][d]);
      }
    out += "],\"orientation\":[";
    for (std::size_t k = 0; k < s.orientation.size(); ++k) {
      const Quat& q = s.orientation[k];
      const double wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
      for (int d = 0; d < 4; ++d) {
        if (k || d) out += ',';
        append_number(out, wxyz[d]);
      }
    }
    out += "],\"cluster\":";
    append_ints(out, s.cluster);
    out += ",\"broken\":";
    append_ints(out, b.broken);
    out += ",\"fragment\":";
    append_ints(out, b.fragment);
    // The walls as the engine drew them at this state (result.h5 /walls): the
    // page shows the same plates and mould as result.xdmf. null for older files.
    const std::optional<WallTable> walls = reader.walls();
    out += ",\"walls\":";
    if (!walls || !s.walls || s.walls->mesh_points.size() != 3 * walls->point_wall.size()) {
      out += "null";
    } else {
      auto vec3s = [&](const std::vector<Vec3>& v) {
        out += '[';
        for (std::size_t k = 0; k < v.size(); ++k)
          for (int d = 0; d < 3; ++d) {
            if (k || d) out += ',';
            append_number(out, v[k][d]);
          }
        out += ']';
      };
      out += "{\"names\":" + json(walls->names).dump() + ",\"kind\":";
      std::vector<std::string> kinds;
      for (const std::int8_t k : walls->kind) kinds.push_back(k == 1 ? "cylinder" : "plane");
      out += json(kinds).dump() + ",\"position\":";
      vec3s(s.walls->position);
      out += ",\"force\":";
      vec3s(s.walls->force);
      out += ",\"triangles\":[";
      for (std::size_t t = 0; t < walls->triangles.size(); ++t)
        for (int d = 0; d < 3; ++d) {
          if (t || d) out += ',';
          out += std::to_string(walls->triangles[t][d]);
        }
      out += "],\"point_wall\":";
      append_ints(out, walls->point_wall);
      out += ",\"points\":[";
      for (std::size_t k = 0; k < s.walls->mesh_points.size(); ++k) {
        if (k) out += ',';
        append_number(out, s.walls->mesh_points[k]);
      }
      out += "]}";
    }
    out += "}";
    return out;
  });
}

std::string shapes_json(const fs::path& file) {
  return with_result(file, [&](const ResultReader& reader) {
    const BodyTable t = reader.bodies();
    std::string out = "{\"shapes\":[";
    for (std::size_t k = 0; k < t.shapes.size(); ++k) {
      const ShapeRecord& sh = t.shapes[k];
      if (k) out += ',';
      out += "{\"kind\":" + json(sh.kind).dump() + ",\"radius\":";
      append_number(out, sh.radius, 9);
      out += ",\"vertices\":[";
      for (std::size_t v = 0; v < sh.vertices.size(); ++v)
        for (int d = 0; d < 3; ++d) {
          if (v || d) out += ',';
          append_number(out, sh.vertices[v][d], 9);
        }
      out += "],\"faces\":[";
      for (std::size_t f = 0; f < sh.faces.size(); ++f) {
        if (f) out += ',';
        append_ints(out, sh.faces[f]);
      }
      out += "]}";
    }
    out += "],\"body_shape\":";
    append_ints(out, t.shape);
    out += ",\"body_cluster\":";
    append_ints(out, t.cluster);
    out += "}";
    return out;
  });
}

void send_result_json(httplib::Response& res, std::string body) {
  // A run's result never changes once written (ids are not reused), so the browser
  // may keep it; `private`: it is one user's.
  res.set_header("Cache-Control", "private, max-age=3600");
  res.status = 200;
  res.set_content(std::move(body), "application/json");
}

}  // namespace

void add_web_routes(HttpApi& api) {
  using Ctx = HttpApi::Ctx;
  auto root = std::make_shared<const WebRoot>(find_web_root(api.cfg_.web_root));
  if (!root->ok)
    std::cerr << "dem-server: no web page at " << root->dir.string()
              << " (no index.html; / answers 503, the API works; --web-root DIR)\n";

  api.route("GET", "/", [root](Ctx& c) { serve_file(*root, "index.html", c.req, c.res); }, true);
  api.route("GET", "/static/(.*)", [root](Ctx& c) { serve_file(*root, c.match[1], c.req, c.res); }, true);

  const std::string id = "/runs/([^/]+)";
  api.route("GET", id + "/snapshots", [&api](Ctx& c) {
    const RunRecord r = api.visible_run(c, c.match[1]);
    send_result_json(c.res, snapshot_list(result_file(r, api.exec_)));
  });
  api.route("GET", id + "/snapshots/([^/]+)", [&api](Ctx& c) {
    const RunRecord r = api.visible_run(c, c.match[1]);
    send_result_json(c.res, snapshot_json(result_file(r, api.exec_), c.match[2], r.id));
  });
  api.route("GET", id + "/shapes", [&api](Ctx& c) {
    const RunRecord r = api.visible_run(c, c.match[1]);
    send_result_json(c.res, shapes_json(result_file(r, api.exec_)));
  });

  // Every visible run's state and progress in one stream. Each message's data is
  // the run's JSON event with its "id"; the first event, "ready", tells the page to
  // (re)read the list now: nothing after it is missed.
  api.route("GET", "/events", [&api](Ctx& c) {
    struct Seen {
      std::uint64_t cursor = 0;
      std::map<std::string, bool> visible;  // run id -> the caller may see it
    };
    auto seen = std::make_shared<Seen>();
    seen->cursor = api.hub_.current_seq();
    const Caller caller = c.caller;
    api.event_stream(
        c, [](bool*) { return std::string("retry: 3000\n\nevent: ready\ndata: {}\n\n"); },
        [&api, seen, caller](bool*) {
          std::string out;
          for (const auto& [run_id, m] : api.hub_.wait_any(seen->cursor, std::chrono::milliseconds(500))) {
            if (m.event != "state" && m.event != "progress") continue;  // bond breaks: the run page's
            auto vis = seen->visible.find(run_id);
            if (vis == seen->visible.end()) {
              const auto r = api.store_.get_run(run_id);
              vis = seen->visible.emplace(run_id, r && caller.may_see(r->owner)).first;
            }
            if (!vis->second) continue;
            json data;
            try {
              data = json::parse(m.data);
            } catch (...) {
              continue;
            }
            if (!data.is_object()) continue;
            data["id"] = run_id;
            out += "event: " + m.event + "\ndata: " + data.dump() + "\n\n";
          }
          return out;
        });
  });
}

}  // namespace tube::server
