#include "scene/run.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <omp.h>

#include "io/ndjson.hpp"
#include "io/result_file.hpp"
#include "observe/history.hpp"
#include "scene/build.hpp"
#include "spec/spec_error.hpp"

#ifndef TUBE_VERSION
#define TUBE_VERSION "0.0.0"
#endif
#ifndef TUBE_GIT_REVISION
#define TUBE_GIT_REVISION "unknown"
#endif

namespace tube {

std::string engine_version() {
  return std::string(TUBE_VERSION) + " (git " + TUBE_GIT_REVISION + ")";
}

namespace {

using Clock = std::chrono::steady_clock;

Snapshot take_snapshot(const World& w) {
  Snapshot s;
  s.time = w.time();
  s.step = w.step_count();
  const int n = w.body_count();
  s.position.reserve(n);
  for (int b = 0; b < n; ++b) {
    s.position.push_back(w.position(b));
    s.orientation.push_back(w.body_orientation(b));
    s.velocity.push_back(w.velocity(b));
    s.angular_velocity.push_back(w.angular_velocity(b));
    s.cluster.push_back(-1);
  }
  return s;
}

BodyTable body_table(const World& w) {
  BodyTable t;
  for (int s = 0; s < w.shape_count(); ++s) {
    const Shape& sh = w.shape(s);
    t.shapes.push_back({sh.kind, sh.radius, sh.vertices, sh.faces});
  }
  for (int b = 0; b < w.body_count(); ++b) {
    t.mass.push_back(w.mass(b));
    t.volume.push_back(w.volume(b));
    t.inertia.push_back(w.principal_inertia(b));
    t.cluster.push_back(-1);
    t.shape.push_back(w.body_shape(b));
  }
  return t;
}

// Steps between two records of something done every `every` simulated seconds
// (0 = every step).
std::int64_t steps_between(double every, double dt) {
  if (every <= 0) return 1;
  return std::max<std::int64_t>(1, std::llround(every / dt));
}

std::string failure_message(const World& w) {
  const Diagnostics& d = w.diagnostics();
  std::ostringstream os;
  os << "simulation failed at step " << d.first_step << " (t = " << d.first_time
     << " s): " << d.first_what << " [non-finite bodies: " << d.non_finite
     << ", excessive overlaps: " << d.excessive_overlaps
     << ", lost contacts: " << d.lost_contacts << "]";
  return os.str();
}

}  // namespace

nlohmann::json run_spec(const RunSpec& spec, const RunOptions& opt) {
  if (spec.kind != "scene") throw RunFailed("run kind '" + spec.kind + "' is not available in this engine version");
  BuiltScene scene = build_scene(spec);
  World& w = *scene.world;
  const double dt = w.settings().dt;
  std::ostream& log = *opt.log;
  NdjsonSink sink(*opt.ndjson);

  log << "tube-dem " << engine_version() << ": scene with " << w.body_count() << " bodies, "
      << w.walls().size() << " walls, " << omp_get_max_threads() << " threads\n"
      << "time step " << dt << " s" << (scene.dt_from_estimate ? " (default: " : " (")
      << dt / scene.dt_critical << " x the stability estimate " << scene.dt_critical << " s)\n";

  const std::int64_t total = std::max<std::int64_t>(
      1, static_cast<std::int64_t>(std::ceil(spec.scene.duration / dt - 1e-9)));
  const std::int64_t hist_every = steps_between(spec.output.history_every, dt);
  const std::int64_t snap_every =
      spec.output.snapshot_every > 0 ? steps_between(spec.output.snapshot_every, dt) : 0;

  SceneHistory hist(w, scene.driven_bodies);
  std::vector<std::vector<double>> columns(hist.names().size());
  auto record = [&]() {
    const std::vector<double> row = hist.row(w);
    for (size_t k = 0; k < row.size(); ++k) columns[k].push_back(row[k]);
    sink.history(hist.names(), row);
  };

  std::filesystem::create_directories(opt.out_dir);
  const std::string path = (std::filesystem::path(opt.out_dir) / "result.h5").string();
  ResultWriter out(path);
  std::vector<Snapshot> snapshots;

  const auto t0 = Clock::now();
  auto last_progress = t0;
  double contact_steps = 0;  // sum over steps of the active contacts
  w.prepare();  // contacts and forces of the initial state: history row 0
  for (;;) {
    if (w.diagnostics().any()) {
      const std::string msg = failure_message(w);
      sink.error(msg, {{"step", w.diagnostics().first_step}, {"time", w.diagnostics().first_time}});
      throw RunFailed(msg);
    }
    const std::int64_t s = w.step_count();
    if (s % hist_every == 0 || s == total) record();
    if (snap_every > 0 && s % snap_every == 0) snapshots.push_back(take_snapshot(w));
    const auto now = Clock::now();
    if (now - last_progress >= std::chrono::duration<double>(opt.progress_interval_s) || s == total) {
      last_progress = now;
      const double elapsed = std::chrono::duration<double>(now - t0).count();
      const double rate = elapsed > 0 ? static_cast<double>(s) / elapsed : 0;
      const double eta = rate > 0 ? static_cast<double>(total - s) / rate : NAN;
      sink.progress(static_cast<double>(s) / static_cast<double>(total), s, w.time(), eta, rate);
    }
    if (s >= total) break;
    w.step();
    contact_steps += static_cast<double>(w.stats().active_contacts);
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();

  nlohmann::json summary = {
      {"kind", spec.kind},
      {"bodies", w.body_count()},
      {"steps", w.step_count()},
      {"time", w.time()},
      {"dt", dt},
      {"dt_critical", scene.dt_critical},
      {"threads", omp_get_max_threads()},
      {"wall_time_s", wall_s},
      {"steps_per_second", static_cast<double>(w.step_count()) / wall_s},
      {"mean_active_contacts", contact_steps / static_cast<double>(w.step_count())},
      {"active_contacts_per_second", contact_steps / wall_s},
      {"ns_per_active_contact_step", contact_steps > 0 ? wall_s * 1e9 / contact_steps : 0.0},
      {"neighbor_rebuilds", w.stats().rebuilds},
      {"neighbor_skin", w.skin()},
      {"kinetic_energy", w.kinetic_energy()},
  };
  nlohmann::json walls = nlohmann::json::object();
  for (const Wall& wl : w.walls()) walls[wl.name] = {wl.force.x(), wl.force.y(), wl.force.z()};
  summary["wall_forces"] = walls;

  RootInfo root;
  root.run_id = opt.run_id;
  root.kind = spec.kind;
  root.engine_version = engine_version();
  root.spec = spec.resolved;
  out.write_root(root);
  out.write_bodies(body_table(w));
  out.write_history(hist.names(), columns, hist.units());
  for (size_t k = 0; k < snapshots.size(); ++k) out.write_snapshot(static_cast<int>(k), snapshots[k]);
  out.write_final(take_snapshot(w));
  out.write_bond_breaks({});
  out.write_summary(summary);
  out.commit();

  sink.summary(summary);
  log << "done: " << w.step_count() << " steps in " << wall_s << " s ("
      << summary["steps_per_second"].get<double>() << " steps/s); result " << path << "\n";
  return summary;
}

}  // namespace tube
