// Contact throughput of the engine on a dense packing of shell sectors.
//
// Scene: NX x NY x NZ shells (default 6 x 6 x 6 = 216 shells = 2,592 sectors, the
// reference measurement of issue 2), each shell 12 sectors of the default
// geometry bonded by 48 bonds of the paper's law (--unbonded: loose sectors),
// axes along x, stacked in a box of 6 plane walls with the shells pressed into
// each other and into the walls by `squeeze` (m), under gravity and friction.
// After a warm-up the same state is stepped with 1 and with 2 threads, in
// alternating blocks of 50 steps (both see the same noisy machine); the
// figures printed are steps per second, active interactions per second and ns
// per active interaction per step, and the speed-up. Active interactions, as in
// the reference code's count: sub-element contacts that overlap plus intact
// bonds (both are evaluated every step). The two runs must end in the same bits.
//
// Usage: contact_bench [NX NY NZ] [--steps N] [--warmup N] [--squeeze M] [--only THREADS]
//                      [--unbonded]
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <omp.h>

#include "scene/shells.hpp"
#include "world/world.hpp"

using namespace tube;

namespace {

std::int64_t intact_bonds(const World& w) {
  return static_cast<std::int64_t>(w.bonds().size()) - w.broken_bonds();
}

struct Figures {
  double steps_per_s, contacts, ns_per_contact;
  std::uint64_t hash;
  std::int64_t rebuilds;
};

Figures measure(World w, int threads, int steps) {
  omp_set_num_threads(threads);
  double contact_steps = 0;
  const std::int64_t r0 = w.stats().rebuilds;
  const auto t0 = std::chrono::steady_clock::now();
  for (int s = 0; s < steps; ++s) {
    w.step();
    contact_steps += static_cast<double>(w.stats().active_contacts + intact_bonds(w));
  }
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (w.diagnostics().any()) {
    std::fprintf(stderr, "bench scene failed: %s\n", w.diagnostics().first_what.c_str());
    std::exit(1);
  }
  return {steps / el, contact_steps / steps, el * 1e9 / contact_steps, w.state_hash(),
          w.stats().rebuilds - r0};
}

// The same state stepped with 1 and with 2 threads in alternating blocks of
// `block` steps, so that both see the same machine (a shared, noisy one): the
// speed-up is a ratio taken within one run.
std::array<Figures, 2> measure_interleaved(const World& w0, int steps, int block) {
  World w[2] = {w0, w0};
  for (World& x : w) x.set_profile(true);
  double elapsed[2] = {0, 0}, contact_steps[2] = {0, 0};
  const std::int64_t r0 = w0.stats().rebuilds;
  for (int done = 0; done < steps; done += block) {
    const int n = std::min(block, steps - done);
    for (int t = 0; t < 2; ++t) {
      omp_set_num_threads(t + 1);
      const auto t0 = std::chrono::steady_clock::now();
      for (int s = 0; s < n; ++s) {
        w[t].step();
        contact_steps[t] += static_cast<double>(w[t].stats().active_contacts + intact_bonds(w[t]));
      }
      elapsed[t] += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
  }
  for (int t = 0; t < 2; ++t) {
    const StepProfile& p = w[t].profile();
    const double us = 1e6 / static_cast<double>(std::max<std::int64_t>(1, p.steps));
    std::printf("  %d thread(s), us per step: drift %.0f, neighbour %.0f, contacts %.0f, walls %.0f, "
                "bonds %.0f, sums %.0f, kick %.0f, breaks %.0f\n",
                t + 1, p.drift * us, p.neighbor * us, p.contacts * us, p.walls * us, p.bonds * us,
                p.sums * us, p.kick * us, p.breaks * us);
  }
  std::array<Figures, 2> out;
  for (int t = 0; t < 2; ++t) {
    if (w[t].diagnostics().any()) {
      std::fprintf(stderr, "bench scene failed: %s\n", w[t].diagnostics().first_what.c_str());
      std::exit(1);
    }
    out[t] = {steps / elapsed[t], contact_steps[t] / steps, elapsed[t] * 1e9 / contact_steps[t],
              w[t].state_hash(), w[t].stats().rebuilds - r0};
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int n[3] = {6, 6, 6};
  int steps = 2000, warmup = 500;
  double squeeze = 2e-6;
  int only = 0;  // measure only this thread count (for profiling)
  bool bonded = true;
  int pos = 0;
  for (int k = 1; k < argc; ++k) {
    if (!std::strcmp(argv[k], "--steps") && k + 1 < argc) {
      steps = std::atoi(argv[++k]);
    } else if (!std::strcmp(argv[k], "--warmup") && k + 1 < argc) {
      warmup = std::atoi(argv[++k]);
    } else if (!std::strcmp(argv[k], "--only") && k + 1 < argc) {
      only = std::atoi(argv[++k]);
    } else if (!std::strcmp(argv[k], "--unbonded")) {
      bonded = false;
    } else if (!std::strcmp(argv[k], "--squeeze") && k + 1 < argc) {
      squeeze = std::atof(argv[++k]);
    } else if (pos < 3 && std::atoi(argv[k]) > 0) {
      n[pos++] = std::atoi(argv[k]);
    } else {
      std::fprintf(stderr, "usage: contact_bench [NX NY NZ] [--steps N] [--warmup N] [--squeeze M] [--only T] [--unbonded]\n"
                           "  NX NY NZ: shells along x, y, z (default 6 6 6, each > 0)\n");
      return std::strcmp(argv[k], "--help") && std::strcmp(argv[k], "-h") ? 2 : 0;
    }
  }

  WorldSettings s;  // the paper's stiffnesses, mu = 0.3
  s.dt = 2e-7;      // the default time step of the shell runs (DESIGN.md section 2)
  s.normal_damping = 0.05;
  World w(s);
  const ShellGeometry g;
  const Shape sector = make_shell_sector(g);
  const int sh = w.add_shape(sector);
  StrengthSampler strengths(BondSettings{}, 42);  // the paper's f_I*, f_II*
  const double D = 2 * g.outer_radius - squeeze, L = g.length - squeeze;
  // Shell axis along world x: local z -> world x.
  const Quat axis_x(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k) {
        // Turn every shell by a different angle about its axis, so the sector
        // interfaces do not line up from shell to shell.
        const Quat spin(Eigen::AngleAxisd(0.37 * (i + 3 * j + 7 * k), Vec3::UnitZ()));
        const Vec3 c((i + 0.5) * L, (j + 0.5) * D, (k + 0.5) * D);
        if (bonded) {
          add_shell(w, sh, g.sectors, 2000, c, axis_x * spin, Vec3::Zero(), Vec3::Zero(),
                    w.cluster_count(), strengths);
        } else {
          for (const Pose& p : shell_sector_poses(sector, g.sectors, c, axis_x * spin))
            w.add_body(sh, 2000, p.position, p.orientation, Vec3::Zero(), Vec3::Zero(), false);
        }
      }
  const Vec3 hi(n[0] * L, n[1] * D, n[2] * D);
  auto plane = [&](const char* name, Vec3 point, Vec3 normal) {
    Wall wl;
    wl.name = name;
    wl.point = point;
    wl.normal = normal;
    w.add_wall(wl);
  };
  plane("x0", Vec3::Zero(), Vec3::UnitX());
  plane("y0", Vec3::Zero(), Vec3::UnitY());
  plane("z0", Vec3::Zero(), Vec3::UnitZ());
  plane("x1", hi, -Vec3::UnitX());
  plane("y1", hi, -Vec3::UnitY());
  plane("z1", hi, -Vec3::UnitZ());

  std::printf("contact_bench: %d shells, %d sector bodies, dt %.3g s (stability estimate %.3g s)\n",
              n[0] * n[1] * n[2], w.body_count(), s.dt, w.critical_time_step());
  omp_set_num_threads(only > 0 ? only : 2);
  w.run(warmup);
  std::printf("after %d warm-up steps: %lld body pairs, %lld active contacts, %lld intact bonds, "
              "skin %.3g m\n",
              warmup, static_cast<long long>(w.stats().listed_pairs),
              static_cast<long long>(w.stats().active_contacts),
              static_cast<long long>(intact_bonds(w)), w.skin());

  {
    const ContactCounts c = w.contact_counts();
    std::printf("  listed: %lld vertex contacts, %lld edge contacts, %lld wall contacts\n"
                "  active: %lld vertex-vertex, %lld vertex-edge, %lld vertex-face, %lld edge-edge, "
                "%lld wall\n",
                (long long)c.listed_vertex, (long long)c.listed_edge, (long long)c.listed_wall,
                (long long)c.active_vv, (long long)c.active_ve, (long long)c.active_vf,
                (long long)c.active_ee, (long long)c.active_wall);
  }
  {
    long long touching = 0, vlisted_idle = 0, elisted_idle = 0;
    for (const BodyPair& p : w.body_pairs()) {
      bool any = false;
      for (int k = p.v0; k < p.v1; ++k) any |= w.vertex_contacts()[k].active != 0;
      for (int k = p.e0; k < p.e1; ++k) any |= w.edge_contacts()[k].active != 0;
      touching += any;
      if (!any) {
        vlisted_idle += p.v1 - p.v0;
        elisted_idle += p.e1 - p.e0;
      }
    }
    std::printf("  body pairs touching: %lld of %zu; contacts listed in untouching pairs: %lld vertex, %lld edge\n",
                touching, w.body_pairs().size(), vlisted_idle, elisted_idle);
  }
  if (only > 0) {
    const Figures f = measure(w, only, steps);
    std::printf("threads %d: %.1f steps/s, %.0f active interactions, %.1f ns per active interaction per step\n",
                only, f.steps_per_s, f.contacts, f.ns_per_contact);
    return 0;
  }
  const auto [f1, f2] = measure_interleaved(w, steps, 50);
  for (const auto& [t, f] : {std::pair{1, f1}, std::pair{2, f2}}) {
    std::printf("threads %d: %.1f steps/s, %.0f active interactions, %.3g interactions/s, "
                "%.1f ns per active interaction per step, %lld rebuilds\n",
                t, f.steps_per_s, f.contacts, f.steps_per_s * f.contacts, f.ns_per_contact,
                static_cast<long long>(f.rebuilds));
  }
  std::printf("speed-up 1 -> 2 threads: %.2f; reference (Rockable, this machine type): "
              "800 ns (1 thread), 560 ns (2 threads) per active interaction per step\n",
              f1.ns_per_contact / f2.ns_per_contact);
  std::printf("bit-identical across thread counts: %s\n", f1.hash == f2.hash ? "yes" : "NO");
  return f1.hash == f2.hash ? 0 : 1;
}
