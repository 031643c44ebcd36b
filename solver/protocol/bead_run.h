#pragma once
// One realisation of the tetrapod hydrogel bead (paper section 2.2.1, SPEC 2.3-2.5): packing,
// precompaction in a shrinking spherical shell, equilibration under cohesion, then a compression
// protocol between two planar walls. RUN.json is described by schemas/run.schema.json.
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

// Mechanisms of docs/mechanisms.md (off by default), switched on for the protocol only: the
// packing is prepared without them, so the same seed gives the same prepared bead either way.
struct MechanismSpec {
  bool drainage = false;
  double permeability = 0.0;       // k [m^2]
  double viscosity = 1.0e-3;       // mu [Pa s] (water at 20 C)
  double drag_range_factor = 2.0;  // drag range / (r_water + r_tetrapod)
  bool pore_pressure = false;      // the water's equation of state (needs drainage)
  double pore_bulk_modulus = 0.0;  // K [Pa]
  double pore_range_factor = 1.5;  // kernel support / (r_i + r_j)
  bool maxwell = false;
  double maxwell_stiffness_ratio = 0.0;  // k_m / (2 h) of each bonded pair, at any lambda
  double maxwell_relaxation_time = 0.0;  // tau [s]
  // The cohesive pairs that carry the element: "tetrapod-tetrapod" (the network's bonds, the
  // default), "tetrapod-water", "water-water" (docs/mechanisms.md §1: which pairs carry the load).
  std::vector<std::string> maxwell_pairs = {"tetrapod-tetrapod"};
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

struct ProtocolResult {
  std::vector<double> time, top_z, bottom_z, force, bottom_force, strain, lateral_width;
  std::vector<std::int64_t> phase;              // 0 approach, 1 loading, 2 unloading, 3 hold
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
  double drag_step_number = 0.0;  // System::drag_step_number() at the end (0 without drainage)
  DragSolveStats drag_solve;      // the implicit drag's solves over the protocol
};

ProtocolResult run_protocol(System& system, const RunSpec& spec,
                            const std::function<void(const std::string&, double)>& progress);

// Writes the realisation atomically (docs/results.md) and an XDMF file beside it for ParaView.
void write_result(const std::string& path, const RunSpec& spec, std::uint64_t seed,
                  const bead::Packing& packing, const PreparationReport& prep,
                  const ProtocolResult& result, double wall_seconds);

// The whole realisation.
void run(const RunSpec& spec, std::uint64_t seed, const std::string& out,
         const std::function<void(const std::string&, double)>& progress);

// Packing files (tetragel-solver pack).
void write_packing(const std::string& path, const bead::Packing& packing,
                   const nlohmann::json& meta);
bead::Packing read_packing(const std::string& path);

}  // namespace tetragel::bead_run
