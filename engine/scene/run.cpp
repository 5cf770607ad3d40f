#include "scene/run.hpp"

#include <chrono>
#include <csignal>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>

#include <omp.h>

#include "io/blob.hpp"
#include "io/checkpoint_file.hpp"
#include "io/ndjson.hpp"
#include "io/result_file.hpp"
#include "io/xdmf.hpp"
#include "scene/build.hpp"
#include "scene/build_run.hpp"
#include "scene/contact_load.hpp"
#include "scene/driver.hpp"
#include "scene/loop_checkpoint.hpp"
#include "scene/records.hpp"
#include "spec/spec_error.hpp"

#ifndef TUBE_VERSION
#define TUBE_VERSION "0.0.0"
#endif
#include "git_revision.hpp"  // generated at every build: TUBE_GIT_REVISION

namespace tube {

std::string engine_version() {
  return std::string(TUBE_VERSION) + " (git " + TUBE_GIT_REVISION + ")";
}

namespace {

using Clock = std::chrono::steady_clock;

// --profile: microseconds per step of each phase of World::step, over the
// steps this process took (StepProfile; the phases are those of world.cpp).
void log_profile(std::ostream& log, const World& w) {
  const StepProfile& p = w.profile();
  if (p.steps == 0) return;
  const double us = 1e6 / static_cast<double>(p.steps);
  const double total = p.drift + p.neighbor + p.contacts + p.walls + p.bonds + p.sums + p.kick + p.breaks;
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(1);
  os << "profile, us per step over " << p.steps << " steps: total " << total * us << " = drift "
     << p.drift * us << " + neighbour list " << p.neighbor * us << " + contacts " << p.contacts * us
     << " + walls " << p.walls * us << " + bonds " << p.bonds * us << " + sums " << p.sums * us
     << " + kick " << p.kick * us << " + breaks and next dt " << p.breaks * us << "; "
     << p.pair_cache_builds << " pair-cache builds, " << p.relisted_bodies << " bodies listed anew, "
     << p.contacts_evaluated << " of " << p.contacts_listed << " listed contacts evaluated\n";
  log << os.str();
}

// Whether the checkpoint's resolved spec (old_text, written by another engine)
// is this one's but for keys this engine added since, at their defaults: every
// key of the old spec is here with the same value, and every key here that the
// old spec lacks is absent from the spec as given (the default filled it in).
// Those keys are listed in *added as JSON pointers. A key the old spec has and
// this one lacks (removed since), or any changed value, is another spec.
bool same_spec_but_new_defaults(const std::string& old_text, const nlohmann::json& now,
                                const nlohmann::json& given, std::string* added) {
  nlohmann::json old;
  try {
    old = nlohmann::json::parse(old_text);
  } catch (const nlohmann::json::exception&) {
    return false;
  }
  std::string list;
  // given_here: the given spec's node at the same place (null when absent).
  auto walk = [&](auto&& self, const nlohmann::json& o, const nlohmann::json& n,
                  const nlohmann::json* given_here, const std::string& at) -> bool {
    if (!o.is_object() || !n.is_object()) return o == n;
    for (const auto& [key, value] : o.items())
      if (!n.contains(key)) return false;
    for (const auto& [key, value] : n.items()) {
      const nlohmann::json* g =
          given_here && given_here->is_object() && given_here->contains(key) ? &given_here->at(key) : nullptr;
      if (!o.contains(key)) {
        if (g) return false;  // the spec sets a key the checkpoint's run did not have
        list += (list.empty() ? "" : ", ") + at + "/" + key;
        continue;
      }
      if (!self(self, o.at(key), value, g, at + "/" + key)) return false;
    }
    return true;
  };
  if (!walk(walk, old, now, &given, "")) return false;
  *added = list;
  return true;
}

// SIGTERM / SIGINT during a run: the loop sees it at the top of its next
// iteration (a consistent state), writes a checkpoint and stops, so that a job
// service that stops its children loses no work.
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

struct StopSignals {
  struct sigaction old_term {}, old_int {};
  StopSignals() {
    g_stop_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, &old_term);
    sigaction(SIGINT, &sa, &old_int);
  }
  ~StopSignals() {
    sigaction(SIGTERM, &old_term, nullptr);
    sigaction(SIGINT, &old_int, nullptr);
  }
};

// When to record something done every `every` simulated seconds (0 = every
// step). A fixed step: every round(every / dt) steps. An adaptive step: at the
// first step at or past each multiple of `every` (the index of the last one done
// is state, checkpointed with the loop).
class Cadence {
 public:
  Cadence(double every, double dt, bool adaptive)
      : every_(every), adaptive_(adaptive),
        steps_(every <= 0 ? 1 : std::max<std::int64_t>(1, std::llround(every / dt))) {}
  bool due(const World& w) {
    if (every_ <= 0) return true;
    if (!adaptive_) return w.step_count() % steps_ == 0;
    const auto k = static_cast<std::int64_t>(std::floor(w.time() / every_ * (1 + 1e-12)));
    if (k <= last_) return false;
    last_ = k;
    return true;
  }
  std::int64_t& last() { return last_; }

 private:
  double every_;
  bool adaptive_;
  std::int64_t steps_;
  std::int64_t last_ = -1;
};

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
  BuiltRun built = build_run(spec, *opt.log);
  BuiltScene& scene = built.scene;
  RunDriver* driver = built.driver.get();
  World& w = *scene.world;
  if (opt.parallel_min > 0) w.set_parallel_min(opt.parallel_min);
  if (opt.profile) w.set_profile(true);
  const double dt = w.params().dt;
  const bool adaptive = w.params().adaptive_dt_fraction > 0;
  std::ostream& log = *opt.log;
  NdjsonSink sink(*opt.ndjson);

  log << "tube-dem " << engine_version() << ": " << driver->describe(w) << ", "
      << omp_get_max_threads() << (omp_get_max_threads() == 1 ? " thread\n" : " threads\n");
  if (adaptive) {
    log << "time step: adaptive, " << w.params().adaptive_dt_fraction
        << " x 2 / omega_max, re-estimated after every step from the active contacts (fastest bonded mode "
        << scene.estimate.omega_bonds << " rad/s; the fixed bound for any contacts would give "
        << dt << " s)\n";
  } else {
    log << "time step " << dt << " s" << (scene.dt_from_estimate ? " (default: " : " (")
        << dt / scene.dt_critical << " x the stability estimate " << scene.dt_critical
        << " s; fastest bonded mode " << scene.estimate.omega_bonds
        << " rad/s, contact bound " << scene.estimate.omega_contacts << " rad/s)\n";
  }

  Cadence hist_due(spec.output.history_every, dt, adaptive);
  Cadence snap_due(spec.output.snapshot_every, dt, adaptive);
  const bool snapshots_on = spec.output.snapshot_every > 0;

  std::vector<std::vector<double>> columns(driver->names().size());
  auto record = [&]() {
    const std::vector<double> row = driver->row(w);
    for (size_t k = 0; k < row.size(); ++k) columns[k].push_back(row[k]);
    sink.history(driver->names(), row);
  };

  std::filesystem::create_directories(opt.out_dir);
  const std::string path = (std::filesystem::path(opt.out_dir) / "result.h5").string();
  // Created at the start, so an unwritable folder fails before hours of run;
  // not by `dem inspect`, which reads the checkpoint and writes nothing there.
  std::optional<ResultWriter> out;
  if (!opt.inspect) out.emplace(path);
  std::vector<Snapshot> snapshots;
  std::vector<BondBreak> breaks;

  const auto t0 = Clock::now();
  auto last_progress = t0;
  auto last_checkpoint = t0;
  double contact_steps = 0;  // sum over steps of the active contacts
  double earlier_wall_s = 0; // wall time of the run's earlier segments (resumed runs)
  const std::string ckpt_path = (std::filesystem::path(opt.out_dir) / "checkpoint").string();
  const std::string spec_text = spec.resolved.dump();
  auto save_checkpoint = [&]() {
    BlobWriter loop;
    loop.put<std::uint64_t>(columns.size());
    for (const auto& c : columns) loop.put_vector(c);
    loop.put<std::uint64_t>(snapshots.size());
    for (const Snapshot& sn : snapshots) put_snapshot(loop, sn);
    loop.put_vector(breaks);  // BondBreak: plain numbers, bit for bit
    loop.put(contact_steps);
    loop.put(earlier_wall_s + std::chrono::duration<double>(Clock::now() - t0).count());
    loop.put(hist_due.last());
    loop.put(snap_due.last());
    BlobWriter drv;
    driver->save(drv);
    write_checkpoint_file(ckpt_path, {{"spec", spec_text},
                                      {"engine", engine_version()},
                                      {"world", w.save_state()},
                                      {"driver", drv.bytes()},
                                      {"loop", loop.bytes()},
                                      {"walls", save_snapshot_walls(snapshots)}});
  };
  if (opt.resume) {
    if (!std::filesystem::exists(ckpt_path)) {
      throw RunFailed("--resume: no checkpoint in " + opt.out_dir + " (the run wrote none yet, or it finished)");
    }
    std::map<std::string, std::string> sec;
    for (auto& [name, bytes] : read_checkpoint_file(ckpt_path)) sec[name] = std::move(bytes);
    for (const char* name : {"spec", "engine", "world", "driver", "loop"}) {
      if (!sec.count(name)) throw RunFailed("checkpoint " + ckpt_path + ": no '" + name + "' section");
    }
    std::string added;  // keys this engine's defaults add to the checkpoint's spec
    const bool same_spec =
        sec["spec"] == spec_text ||
        (opt.resume_any_engine && sec["engine"] != engine_version() &&
         same_spec_but_new_defaults(sec["spec"], spec.resolved, spec.given, &added));
    if (!same_spec) {
      if (!opt.inspect)
        throw RunFailed("checkpoint " + ckpt_path + " belongs to another spec: resume with the spec the run was started with" +
                        (opt.resume_any_engine ? std::string(" (--resume-any-engine accepts only keys this engine adds at their defaults, and none the spec sets)") : std::string()));
      log << "inspect: the checkpoint's resolved spec differs from this one (another engine's defaults?); "
             "the world's counts and structure hash still have to match\n";
    }
    if (sec["engine"] != engine_version() && !opt.inspect) {
      if (!opt.resume_any_engine) {
        throw RunFailed("checkpoint " + ckpt_path + " was written by engine " + sec["engine"] +
                        ", this is " + engine_version() +
                        ": a resumed run would not give the same bits (--resume-any-engine resumes it anyway)");
      }
      log << "resuming a checkpoint of engine " << sec["engine"] << " with engine " << engine_version()
                << " (--resume-any-engine): the results will not be the bits of an uninterrupted run\n";
      if (!added.empty())
        log << "keys this engine adds to the checkpoint's spec, at their defaults: " << added << "\n";
    }
    w.load_state(sec["world"]);
    BlobReader drv(sec["driver"], "checkpoint " + ckpt_path + " (driver)");
    driver->load(drv);
    if (opt.inspect) {  // what carries the load of the saved state, then stop (the
      // loop's section, history and snapshots, is not needed and may be another engine's)
      nlohmann::json rec = {{"type", "contact_load"}, {"step", w.step_count()}, {"time", w.time()}};
      nlohmann::json state = nlohmann::json::object();
      const std::vector<double> row = driver->row(w);
      for (size_t k = 0; k < row.size(); ++k) state[driver->names()[k]] = row[k];
      rec["state"] = state;
      rec.update(contact_load_report(w));
      *opt.ndjson << rec.dump() << "\n";
      return rec;
    }
    BlobReader loop(sec["loop"], "checkpoint " + ckpt_path + " (loop)");
    const auto ncol = loop.get<std::uint64_t>();
    if (ncol != columns.size()) throw RunFailed("checkpoint " + ckpt_path + ": history columns differ");
    for (auto& c : columns) c = loop.get_vector<double>();
    const auto nsnap = loop.get<std::uint64_t>();
    for (std::uint64_t k = 0; k < nsnap; ++k) snapshots.push_back(get_snapshot(loop));
    // The snapshots' wall states (a checkpoint of an engine before them has none).
    if (sec.count("walls")) load_snapshot_walls(sec["walls"], "checkpoint " + ckpt_path + " (walls)", snapshots);
    breaks = loop.get_vector<BondBreak>();
    contact_steps = loop.get<double>();
    earlier_wall_s = loop.get<double>();
    hist_due.last() = loop.get<std::int64_t>();
    snap_due.last() = loop.get<std::int64_t>();
    log << "resumed from " << ckpt_path << " at step " << w.step_count() << " (t = " << w.time()
        << " s)\n";
  } else {
    w.prepare();  // contacts and forces of the initial state: history row 0
    driver->observe(w);
  }
  // Rate and ETA count this process's steps only (a resumed run starts at its checkpoint).
  const std::int64_t start_step = w.step_count();
  const double start_fraction = driver->fraction(w);
  bool first_iteration = true;
  bool first_progress = true;
  const StopSignals stop_signals;
  for (;;) {
    if (g_stop_signal != 0) {
      const int sig = g_stop_signal;
      std::ostringstream os;
      os << "stopped by signal " << sig << " at step " << w.step_count() << " (t = " << w.time()
         << " s)";
      if (opt.checkpoint_every_s > 0) {
        save_checkpoint();
        sink.checkpoint(w.step_count(), w.time());
        os << "; checkpoint " << ckpt_path << " written: --resume continues from here";
      } else {
        os << "; no checkpoint (--checkpoint-every 0)";
      }
      sink.error(os.str(), {{"step", w.step_count()}, {"time", w.time()}, {"signal", sig}});
      if (opt.profile) log_profile(log, w);
      throw RunInterrupted(os.str(), sig);
    }
    // A checkpoint holds the state at the top of an iteration, before its step's
    // records: a resumed run starts exactly here.
    if (opt.checkpoint_every_s > 0 && !first_iteration &&
        Clock::now() - last_checkpoint >= std::chrono::duration<double>(opt.checkpoint_every_s)) {
      save_checkpoint();
      sink.checkpoint(w.step_count(), w.time());
      last_checkpoint = Clock::now();
    }
    first_iteration = false;
    if (w.diagnostics().any()) {
      const std::string msg = failure_message(w);
      sink.error(msg, {{"step", w.diagnostics().first_step}, {"time", w.diagnostics().first_time}});
      throw RunFailed(msg);
    }
    // Interface failures of the last step: one event each, in order.
    for (size_t k = breaks.size(); k < w.breaks().size(); ++k) {
      const BondBreak b = break_record(w, w.breaks()[k]);
      breaks.push_back(b);
      sink.event({{"event", "bond_break"},
                  {"step", b.step},
                  {"time", b.time},
                  {"cluster", b.cluster},
                  {"sector_a", b.sector_a},
                  {"sector_b", b.sector_b},
                  {"fI_ratio", b.fI_ratio},
                  {"fII_ratio", b.fII_ratio},
                  {"bonds_broken", w.broken_bonds()}});
    }
    const std::int64_t s = w.step_count();
    const bool done = driver->finished(w);
    if (hist_due.due(w) || done) record();
    if (snapshots_on && snap_due.due(w)) snapshots.push_back(take_snapshot(w));
    const auto now = Clock::now();
    if (first_progress || now - last_progress >= std::chrono::duration<double>(opt.progress_interval_s) ||
        done) {
      first_progress = false;  // one at once: the run's constants reach the reader early
      last_progress = now;
      const double elapsed = std::chrono::duration<double>(now - t0).count();
      const double rate = elapsed > 0 ? static_cast<double>(s - start_step) / elapsed : 0;
      const double frac = driver->fraction(w);
      const double eta = frac > start_fraction && elapsed > 0
                             ? elapsed * (1 - frac) / (frac - start_fraction)
                             : NAN;
      sink.progress(frac, s, w.time(), eta, rate, earlier_wall_s + elapsed, driver->constants());
    }
    if (done) break;
    driver->control(w);
    w.step();
    driver->observe(w);
    contact_steps += static_cast<double>(w.stats().active_contacts);
  }
  const double wall_s = earlier_wall_s + std::chrono::duration<double>(Clock::now() - t0).count();
  const double steps = static_cast<double>(std::max<std::int64_t>(1, w.step_count()));

  nlohmann::json summary = {
      {"kind", kind_name(spec.kind)},
      {"bodies", w.body_count()},
      {"bonds", w.bonds().size()},
      {"steps", w.step_count()},
      {"time", w.time()},
      {"dt", adaptive ? w.time() / steps : dt},  // adaptive: the mean step
      {"dt_adaptive", adaptive},
      {"dt_min", adaptive ? w.stats().dt_min : dt},
      {"dt_max", adaptive ? w.stats().dt_max : dt},
      {"dt_critical", scene.dt_critical},
      {"omega_bonds", scene.estimate.omega_bonds},
      {"omega_contacts_bound", scene.estimate.omega_contacts},
      {"threads", omp_get_max_threads()},
      {"wall_time_s", wall_s},
      {"steps_per_second", steps / wall_s},
      {"mean_active_contacts", contact_steps / steps},
      {"active_contacts_per_second", contact_steps / wall_s},
      {"ns_per_active_contact_step", contact_steps > 0 ? wall_s * 1e9 / contact_steps : 0.0},
      {"neighbor_rebuilds", w.stats().rebuilds},
      {"neighbor_skin", w.skin()},
      {"kinetic_energy", w.kinetic_energy()},
  };
  driver->summarize(w, summary);

  RootInfo root;
  root.run_id = opt.run_id;
  root.kind = kind_name(spec.kind);
  root.engine_version = engine_version();
  root.spec = spec.resolved;
  // A result.xdmf of an earlier run in this folder would describe the wrong file.
  const std::string xdmf_path = (std::filesystem::path(opt.out_dir) / "result.xdmf").string();
  std::error_code ec;
  std::filesystem::remove(xdmf_path, ec);
  const auto write_t0 = Clock::now();
  const BondTable bonds = bond_table(w);
  std::optional<SurfaceMesh> mesh;
  if (spec.output.mesh) mesh = surface_mesh(w);
  double derived_s = 0;  // fragments and mesh placement (s), apart from the HDF5 writes
  const std::vector<WallShape> walls = wall_shapes(w);
  const WallMeshTopology wall_topology = wall_mesh_topology(walls);
  const std::vector<double> reach = body_reach(w);
  auto derive = [&](Snapshot& sn) {
    const auto t = Clock::now();
    add_derived_fields(sn, bonds, mesh);
    if (sn.walls) sn.walls->mesh_points = wall_mesh_points(walls, sn.walls->position, sn.position, reach);
    derived_s += std::chrono::duration<double>(Clock::now() - t).count();
  };
  out->write_root(root);
  out->write_bodies(body_table(w));
  if (mesh) out->write_mesh(mesh_table(*mesh, w));
  out->write_walls(wall_table(w, wall_topology));
  out->write_history(driver->names(), columns, driver->units());
  for (size_t k = 0; k < snapshots.size(); ++k) {
    derive(snapshots[k]);
    out->write_snapshot(static_cast<int>(k), snapshots[k]);
    snapshots[k].mesh.reset();  // one snapshot's mesh in memory at a time
  }
  Snapshot fin = take_snapshot(w);
  derive(fin);
  out->write_final(fin);
  if (!w.bonds().empty()) out->write_bonds(bonds);
  out->write_bond_breaks(breaks);
  out->write_summary(summary);
  out->commit();
  // After the commit: the XDMF refers to result.h5 datasets that now exist.
  const auto xdmf_t0 = Clock::now();
  write_result_xdmf(path, xdmf_path);
  const auto write_t1 = Clock::now();
  // The result is complete: the checkpoint has nothing left to resume.
  std::filesystem::remove(ckpt_path, ec);

  sink.summary(summary);
  log << "done: " << w.step_count() << " steps in " << wall_s << " s ("
      << summary["steps_per_second"].get<double>() << " steps/s); result " << path << " and "
      << xdmf_path << " (written in " << std::chrono::duration<double>(write_t1 - write_t0).count()
      << " s: fragments and mesh " << derived_s << " s, result.xdmf "
      << std::chrono::duration<double>(write_t1 - xdmf_t0).count() << " s)\n";
  if (opt.profile) log_profile(log, w);
  return summary;
}

}  // namespace tube
