#pragma once
// One realisation of the tetrapod hydrogel bead (paper section 2.2.1, SPEC 2.3-2.5): packing,
// precompaction in a shrinking spherical shell, equilibration under cohesion, then a compression
// protocol between two planar walls. RUN.json is described by schemas/run.schema.json.
#include <cmath>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "solver/bead/packing.h"
#include "solver/engine/system.h"
#include "solver/io/scene.h"  // InputError

namespace tetragel::bead_run {

// Material and law parameters of a bead (Table 1b, Table 3a), cohesion given at lambda = 1.
struct BeadParameters {
  double youngs_modulus = 1.0e8;
  double poisson_ratio = 0.3;
  double restitution = 0.3;
  double friction_particle = 0.7;
  double friction_wall = 0.4;
  double rolling_friction = 0.8;
  double rolling_damping = 0.0;
  std::string rolling_model = "epsd2";
  double dt_rayleigh_fraction = 0.1;
  // Truncated-harmonic cohesion, species 1 = tetrapod, 2 = water (Table 3a).
  double h11 = 233.0, h22 = 5.12, h12 = 1.98;  // [N/m] at lambda = 1
  double s_eq11 = 1.98, s_eq22 = 1.97, s_eq12 = 1.97;
  double s_max = 2.10;
};

enum class ProtocolKind { kMonotonic, kCyclic, kRelaxation };

struct ProtocolSpec {
  ProtocolKind kind = ProtocolKind::kMonotonic;
  double rate = 3.0e-3;               // [m/s]
  double max_strain = 0.60;           // monotonic
  double target_strain = 0.30;        // cyclic / relaxation
  double hold_time = 0.1;             // relaxation [s]
  double pre_compression_rate = 0.0;  // [m/s], 0: single-stage
  double approach_gap = 0.0;          // [m]
  double sample_strain = 0.001;
};

// The Biot pore fluid's default kernel support / (r_i + r_j): its SPH Laplacian of a quadratic
// field is 0.36 of the exact one at 1.5 (the pore pressure's default), 0.84 at 2, 0.94 at 2.5.
inline constexpr double kBiotPressureRangeFactor = 2.5;
// The aging factor a run accepts (mechanisms.aging): the paper's beads stiffen by tens of per
// cent over a year; a factor beyond these is an input error, not an aged bead.
inline constexpr double kMinAgingFactor = 0.1, kMaxAgingFactor = 10.0;

// Mechanisms of docs/mechanisms.md (off by default), switched on for the protocol only: the
// packing is prepared without them, so the same seed gives the same prepared bead either way.
struct MechanismSpec {
  bool drainage = false;
  double permeability = 0.0;       // k [m^2]
  double viscosity = 1.0e-3;       // mu [Pa s] (water at 20 C)
  double drag_range_factor = 2.0;  // drag range / (r_water + r_tetrapod)
  // "interphase": the Darcy drag between the water spheres and the network, with the optional
  // pore pressure below; "biot": the water as a continuum pore fluid of the whole assembly, its
  // pressure diffusing by Darcy's law and drained at the free surface (pore_bulk_modulus is then
  // the Biot modulus, required; the drag's range is not used).
  std::string drainage_model = "interphase";
  bool pore_pressure = false;      // the water's equation of state (needs drainage)
  double pore_bulk_modulus = 0.0;  // K [Pa]
  double pore_range_factor = 1.5;  // kernel support / (r_i + r_j)
  bool maxwell = false;
  double maxwell_stiffness_ratio = 0.0;  // k_m / (2 h) of each bonded pair, at any lambda
  double maxwell_relaxation_time = 0.0;  // tau [s]
  // The cohesive pairs that carry the element: "tetrapod-tetrapod" (the network's bonds, the
  // default), "tetrapod-water", "water-water" (docs/mechanisms.md §1: which pairs carry the load).
  std::vector<std::string> maxwell_pairs = {"tetrapod-tetrapod"};
  // Aging: the bead stiffened (or softened) by storage, every elastic constant of the contact
  // laws (Hertz Y* and G* of every species and wall pair, the cohesion h, a Maxwell element's
  // k_m) times exp(stiffening_per_day (age_days - reference_age_days)); the restitution, friction
  // and ranges are the material's and stay.
  bool aging = false;
  double age_days = 0.0, aging_reference_days = 0.0, aging_per_day = 0.0;
  double aging_factor() const {
    return aging ? std::exp(aging_per_day * (age_days - aging_reference_days)) : 1.0;
  }
  // Rate-time similarity: the walls move alpha times faster and every time constant of the
  // mechanisms is divided by alpha (tau / alpha; permeability x alpha), holds last 1 / alpha.
  double time_scale = 1.0;
};

struct RunSpec {
  std::string preset = "coarse";
  double lambda = 2.0;
  double diameter_ratio = 1.0;
  std::string packing_file;
  BeadParameters params;
  double precompaction_volume_fraction = 0.50;
  double precompaction_shell_speed = 0.02;       // [m/s]
  double precompaction_shell_stiffness = 100.0;  // [N/m] at lambda = 1
  double preparation_damping_time = 2.0e-4;      // [s] drag time of the preparation stages
  double equilibration_force_ratio = 0.02;
  double equilibration_max_time = 0.01;  // [s]
  ProtocolSpec protocol;
  MechanismSpec mechanisms;
  double strain_grid_step = 0.005;
  std::vector<double> snapshot_strains{0.1, 0.3, 0.5};
  // The protocol's time step over the prepared bead's (tetragel-solver run --time-step-factor):
  // the orchestrator's remedy for a run that went unstable (docs/database.md). The packing and
  // its preparation keep their step, so a seed gives the same prepared bead at any factor. Not
  // part of RUN.json; the result records it (derived.protocol_time_step_factor).
  double protocol_time_step_factor = 1.0;
  nlohmann::json resolved;  // RUN.json with every default filled in
};

// Validates RUN.json (schema + cross-field rules) and fills defaults. Throws InputError.
RunSpec parse_run(const nlohmann::json& run, const std::string& source);
bead::PackingRecipe recipe_for(const RunSpec& spec);

// The System of a packing: tetrapods (species 0 "tetrapod") and water (species 1 "water"),
// Hertz-Mindlin with rolling resistance and cohesion, two walls parked far from the bead.
System build_system(const bead::Packing& packing, const RunSpec& spec);

// Switches the mechanisms of spec.mechanisms on in a prepared system (run_protocol calls it), with
// the time constants divided by the time scale.
void enable_mechanisms(System& system, const RunSpec& spec);

struct PreparationReport {
  std::uint64_t precompaction_steps = 0;
  double shell_final_radius = 0.0;
  std::uint64_t equilibration_steps = 0;
  double equilibration_force_ratio = 0.0;  // reached
  bool equilibration_capped = false;       // the cap was hit before the criterion held
  double bead_diameter = 0.0;              // after equilibration: 2 x max |x| + r
  double bead_volume_fraction = 0.0;       // solid volume / sphere of bead_diameter
};

PreparationReport prepare(System& system, const bead::Packing& packing, const RunSpec& spec,
                          const std::function<void(const std::string&, double)>& progress);

// Contact-force shares by species pair: tetrapod-tetrapod, tetrapod-water, water-water.
struct ForceShares {
  double tetrapod_tetrapod = 0, tetrapod_water = 0, water_water = 0;
  std::size_t contacts = 0;
};
ForceShares force_shares(const System& system);

struct Snapshot {
  double strain = 0;
  std::vector<double> position;  // N x 3
  std::vector<double> radius;
  std::vector<std::int64_t> species;
  ForceShares shares;
};

// Rate-time similarity's resolution check (docs/mechanisms.md §3). The quasi-static check (the
// inertial number) covers the loading; this one covers the mechanisms' times, which are divided
// by alpha while the bead's own inertial time is not. The bead's wave time is
// t_w = H0 sqrt(rho / M), rho its mean density (mass / (pi/6 H0 W0^2)) and M = P / eps its
// secant modulus at the peak force (P = F_max / (pi W0^2 / 4)). Each mechanism's half-time in
// simulated time is estimated from its parameters: a Maxwell element's tau ln 2 / alpha; the
// drainage's Biot half-time over the half-height, 0.0305 (H0 / 2)^2 mu (1/M + 1/K) / (alpha k)
// (a sphere's 50 % consolidation, K the pore pressure's modulus, 1/K = 0 without it); and, for a
// hold that relaxes by 5 % or more, the hold's measured half-time (to half of its drop). A time
// below kResolvedWaveTimes wave times is not resolved: the bead's inertial response is part of
// it, and its real-time reading (alpha x) is too long.
inline constexpr double kResolvedWaveTimes = 10.0;
inline constexpr double kSphereConsolidationHalfTime = 0.0305;  // c t / a^2 at 50 % (Crank)
inline constexpr double kHoldRelaxedMin = 0.05;  // a hold relaxed by less: its t50 is noise

struct MechanismTime {
  std::string source;      // "maxwell", "drainage" (estimates), "hold" (measured)
  double half_time = 0.0;  // [s of simulated time]
  double ratio = 0.0;      // half_time / wave_time
};

struct TimeScaleCheck {
  bool applies = false;           // a mechanism was on and the bead was loaded
  double density = 0.0;           // [kg/m^3]
  double apparent_modulus = 0.0;  // [Pa]
  double wave_time = 0.0;         // [s]
  std::vector<MechanismTime> times;
  double min_ratio = 0.0;
  bool resolved = true;
};

// The check of one run: hold_time and hold_force are the hold's samples (empty: no hold).
TimeScaleCheck time_scale_check(const MechanismSpec& m, double initial_height, double initial_width,
                                double peak_force, double peak_strain, double mass,
                                const std::vector<double>& hold_time,
                                const std::vector<double>& hold_force);

struct ProtocolResult {
  std::vector<double> time, top_z, bottom_z, force, bottom_force, strain, lateral_width;
  std::vector<std::int64_t> phase;  // 0 approach, 1 loading, 2 unloading, 3 hold
  // The Biot pore fluid's mixture-volume means of p and |p| [Pa], and the fluid drained through
  // the free surface since the protocol started [m^3] (empty without it).
  std::vector<double> pore_pressure_mean, pore_pressure_abs_mean, pore_fluid_drained;
  double contact_time = 0;                      // strain origin
  double initial_height = 0;                    // bead height at the strain origin [m]
  double initial_width = 0;                     // lateral width at the strain origin [m]
  std::vector<double> grid_strain, grid_force;  // loading branch on the uniform grid
  double tar30 = 0, poisson_apparent = 0;       // NaN when the strain was not reached
  double residual_strain = 0;                   // cyclic
  std::vector<Snapshot> snapshots;
  std::uint64_t steps = 0;
  std::string
      ended_early;  // empty, or why the protocol stopped before its end (e.g. wall pass-through)
  // Rate-time similarity: series times are simulated times; real time = time_scale x time.
  double time_scale = 1.0;
  double wall_speed = 0.0;  // simulated loading speed [m/s]
  // I = (v / H0) d_water sqrt(rho_water / P) at the peak force, P = F_max / (pi W0^2 / 4):
  // quasi-static while well below 1e-3.
  double inertial_number = 0.0;
  double dt = 0.0;                // the protocol's time step [s]
  double drag_step_number = 0.0;  // System::drag_step_number() at the end (0 without drainage)
  DragSolveStats drag_solve;      // the implicit drag's solves over the protocol
  PoreFluidStats pore_fluid;      // the Biot pore fluid at the end (drainage model "biot")
  double pore_fluid_diffusion_max = 0.0;  // its largest diffusion number over the protocol
  TimeScaleCheck time_check;              // the mechanisms' times against the bead's wave time
};

ProtocolResult run_protocol(System& system, const RunSpec& spec,
                            const std::function<void(const std::string&, double)>& progress);

// Writes the realisation atomically (docs/results.md) and an XDMF file beside it for ParaView.
void write_result(const std::string& path, const RunSpec& spec, std::uint64_t seed,
                  const bead::Packing& packing, const PreparationReport& prep,
                  const ProtocolResult& result, double wall_seconds);

// A realisation that became unstable while its packing was prepared, before the protocol: a
// smaller protocol step (RunSpec::protocol_time_step_factor) cannot help it. tetragel-solver
// exits with status 4 for it, 3 for an instability in the protocol.
class PreparationUnstable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The whole realisation.
void run(const RunSpec& spec, std::uint64_t seed, const std::string& out,
         const std::function<void(const std::string&, double)>& progress);

// Packing files (tetragel-solver pack).
void write_packing(const std::string& path, const bead::Packing& packing,
                   const nlohmann::json& meta);
bead::Packing read_packing(const std::string& path);

}  // namespace tetragel::bead_run
