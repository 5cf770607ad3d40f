// Run specification after parsing and validation: every value present and
// checked (DESIGN.md section 4). SI units. Produced by parse_spec(); consumed by
// the scene builders.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/types.hpp"
#include "geometry/shape.hpp"
#include "spec/run_kinds.hpp"

namespace tube {

struct ContactSettings {
  double kn = 5.5e6;             // normal stiffness k_n (N/m)
  double kt = 5.5e6;             // tangential stiffness k_t (N/m)
  double friction = 0.3;         // Coulomb coefficient mu between bodies (-)
  double wall_friction = 0.3;    // Coulomb coefficient mu against walls (-)
  double normal_damping = 0.0;   // damping ratio zeta of the normal dashpot (-)
  double max_overlap = 1.0;      // monitor: overlap / smaller rounding radius that fails a run (-)
  std::optional<double> neighbor_skin;  // neighbour-list skin (m); absent: the kind's default
};

// Bond law of the paper, Eqs. 2.1 and 2.2 (used from the shells issue on).
struct BondSettings {
  double kI = 5.5e6;            // mode I (opening) stiffness k_I (N/m)
  double kII = 5.5e6;           // mode II (sliding) stiffness k_II (N/m)
  double fI = 85;               // mode I yield force f_I* (N)
  double fII = 50;              // mode II yield force f_II* (N)
  double q = 2;                 // shape exponent of the yield function (-)
  double weibull_modulus = 0;   // 0 = every interface has f_I*; > 0 = Weibull scatter (-)
  bool tangential_damping = false;    // a dashpot on the sliding velocity too
  bool yield_on_total_force = false;  // Eq. 2.2 on the force with its dashpots
};

struct TimeSettings {
  std::optional<double> dt;        // time step (s); absent = fraction of the estimate
  double numerical_damping = 0.0;  // Cundall damping of body resultants, [0, 1) (-)
  double dt_fraction = 0.4;        // without dt: dt = this x the stability estimate (-)
  bool adaptive = false;           // without dt: re-estimated at every list rebuild
};

struct OutputSettings {
  double history_every = 0;   // simulated seconds between history rows (0 = every step)
  double snapshot_every = 0;  // simulated seconds between snapshots (0 = none) (s)
  bool mesh = true;           // record the surface mesh for result.xdmf (result_file.hpp /mesh)
};

struct ShapeSpec {
  enum class Kind { sphere, box, shell_sector, polyhedron } kind = Kind::sphere;
  double radius = 0;                     // sphere radius (m)
  Vec3 size = Vec3::Zero();              // box outer extent (m)
  double rounding_radius = 0;            // box / polyhedron rounding radius (m)
  std::vector<Vec3> vertices;            // polyhedron vertices, local frame (m)
  std::vector<std::vector<int>> faces;   // polyhedron faces
};

struct BodySpec {
  ShapeSpec shape;
  double density = 2000;                     // kg/m^3 (schema default: the paper's baked clay)
  Vec3 position = Vec3::Zero();              // centre of mass, world (m)
  Quat orientation = Quat::Identity();       // local frame -> world
  Vec3 velocity = Vec3::Zero();              // world (m/s)
  Vec3 angular_velocity = Vec3::Zero();      // world (rad/s)
  bool driven = false;                       // velocity imposed, never changed
};

struct WallSpec {
  enum class Kind { plane, cylinder } kind = Kind::plane;
  std::string name;
  Vec3 point = Vec3::Zero();     // plane: a point on it; cylinder: a point on the axis (m)
  Vec3 normal = Vec3::UnitZ();   // plane: unit normal towards the side it holds bodies on
  Vec3 axis = Vec3::UnitZ();     // cylinder: unit axis direction
  double radius = 0;             // cylinder radius (m); bodies are held inside
  Vec3 velocity = Vec3::Zero();  // imposed translation velocity (m/s)
};

// A group of `bodies` (indices into SceneSpec::bodies) glued into one cluster:
// every vertex pair of two of them whose spheres touch is bonded.
struct ClusterSpec {
  std::vector<int> bodies;
};

// One whole bonded shell of the spec's `shell` geometry; its axis is the local z
// axis of `orientation`, its centre (the centre of the tube) at `position`.
struct ShellSpec {
  Vec3 position = Vec3::Zero();          // centre of the shell, world (m)
  Quat orientation = Quat::Identity();   // shell frame -> world
  Vec3 velocity = Vec3::Zero();          // world (m/s)
  Vec3 angular_velocity = Vec3::Zero();  // world (rad/s), about the shell's centre
};

struct SceneSpec {
  double duration = 0;                          // simulated time (s)
  Vec3 gravity = Vec3(0, 0, -9.81);             // m/s^2
  std::vector<BodySpec> bodies;
  std::vector<WallSpec> walls;
  std::vector<ClusterSpec> clusters;
  std::vector<ShellSpec> shells;                // their sectors come after `bodies`
};

// Radial compression of one shell between two plates (paper section 2.2, Fig. 4).
struct RadialSpec {
  double plate_velocity = 0.01;             // speed of the upper plate, downwards (m/s)
  std::optional<double> max_displacement;   // plate travel from first contact (m);
                                            // absent = until the shell is broken and unloaded
  // Rotation of the shell about its axis (rad): 0 = a cut plane under each plate
  // ("cut_under_plates"), pi / sectors = a sector's middle under each plate
  // ("sector_under_plates").
  double orientation_angle = 0;
  // The spec's value: "cut_under_plates", "sector_under_plates", or the degrees as
  // text ("15 deg").
  std::string orientation = "cut_under_plates";
  Vec3 gravity = Vec3(0, 0, -9.81);          // m/s^2
};

// Gravity deposition of a sample into a cylindrical mould (paper section 3.1).
struct DepositionSpec {
  std::optional<int> preset;        // Table 1 sample number (1..6), when one was named
  int clusters = 203;               // shells
  double mould_diameter = 0.11;     // m
  double friction = 0.02;           // Coulomb coefficient between shells (-), calibrated on preset 6 (schema)
  double wall_friction = 0.02;      // Coulomb coefficient against the mould and plates (-); default: friction
  double initial_speed = 1;         // m/s, random direction per shell
  double rest_kinetic_energy = 1e-5;  // rest threshold, fraction of N m_shell g R_ext (-)
  double rest_time = 0.01;          // s the kinetic energy must stay below it
  double max_time = 5;              // s
  double grid_gap = 0.001;          // m
  double seating_stress = 1000;     // Pa on the upper plate that measures h0 (0 = no plate)
  double seating_velocity = 0.05;   // m/s, the seating plate's largest speed
  bool seating_window_mean = false; // seating_test "window_mean": the stress averaged over rest_time
  bool rigid_shells = true;         // each shell one rigid body while depositing
  bool horizontal = false;          // orientations: axes horizontal (else uniformly random)
  Vec3 gravity = Vec3(0, 0, -9.81); // m/s^2
};

// Oedometric compression of a deposited sample (paper sections 3.2, 3.3).
struct OedometerSpec {
  enum class Source { file, run, deposition } source = Source::deposition;
  std::string sample_file;          // Source::file
  std::string sample_run;           // Source::run (the server resolves it to a file)
  DepositionSpec deposition;        // Source::deposition (inline)
  // Source::file / run: a deposition that stopped at max_time without coming to
  // rest (summary at_rest: false) is refused unless this is true.
  bool accept_unsettled = false;
  double plate_velocity = 0.05;     // m/s
  double max_strain = 0.6;          // Hencky (-)
  double friction = 0.3;            // Coulomb coefficient between shells (-)
  Vec3 gravity = Vec3(0, 0, -9.81); // m/s^2
};

struct RunSpec {
  RunKind kind = RunKind::scene;  // spec/run_kinds.hpp; kind_name(kind) is the spec's "kind"
  std::string name;
  std::uint64_t seed = 42;
  int threads = 0;    // 0 = let the CLI/OMP decide
  ContactSettings contact;
  BondSettings bond;
  TimeSettings time;
  OutputSettings output;
  ShellGeometry shell;
  double shell_density = 2000;  // kg/m^3
  SceneSpec scene;            // RunKind::scene
  RadialSpec radial;          // RunKind::radial
  DepositionSpec deposition;  // RunKind::deposition
  OedometerSpec oedometer;    // RunKind::oedometer
  nlohmann::json resolved;  // the spec with every default applied (what `dem validate` prints)
  nlohmann::json given;     // the spec as written, before any default (what the user set)
};

}  // namespace tube
