#pragma once
// Geometric packing of one hydrogel bead (SPEC 2.3 steps 1-4, paper section 2.2.1): water
// meso-particles on an fcc lattice, a surface shell of tetrapods on a geodesic sphere, randomly
// inserted tetrapods in concentric shells, removal of water that overlaps a tetrapod.
// Precompaction (step 5) needs the DEM engine and takes a Packing as its input.
// docs/packing.md explains every choice made here and lists measured statistics.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "solver/bead/tetrapod.h"
#include "solver/state/quat.h"
#include "solver/state/vec3.h"

namespace tetragel::bead {

struct PackingRecipe {
  std::string label;                  // where the numbers come from (paper preset, coarse, test)
  double resolution = 1.0;            // lambda: particle radii x lambda, counts / lambda^3
  double bead_diameter_target = 0.0;  // d [m], the bead after cohesive shrinkage (not used to
                                      // place particles; kept to report volume fractions)
  double fcc_domain_diameter = 0.0;   // [m] the sphere everything is placed in
  double water_radius = 0.0;          // r2 [m]
  double tetrapod_sphere_diameter = 0.0;  // D [m]
  double interlocking = 0.0;              // xi / D [-]
  double tetrapod_density = 0.0;          // rho1 [kg/m^3]
  double water_density = 0.0;             // rho2 [kg/m^3]
  std::size_t n_tetrapods = 0;            // N1, surface shell included
  int geodesic_frequency = 0;             // f: the surface shell holds 20 f^2 tetrapods
  int n_shells = 0;                       // concentric shells of the randomly placed tetrapods
  std::size_t target_water_count = 0;     // N2 the lattice spacing is calibrated to

  // Position of one lattice site, in units of the cubic cell edge. A site at the bead centre
  // would group the sites into symmetric shells of up to 48 equidistant sites, so that the count
  // inside the domain (and hence N2) could only change in steps of tens of sites as the spacing
  // varies, and the calibration could not meet its target. With this shift (the fractional parts
  // of sqrt 2, sqrt 3, sqrt 5, independent over the rationals) no two sites are equidistant from
  // the centre: |x|^2 - |x'|^2 is an integer plus 4 shift . (u - u') in lattice units, which is
  // irrational for u != u'. (Shifts from one irrational, e.g. multiples of the golden ratio, are
  // not enough: they leave ties.)
  Vec3 lattice_shift{0.41421356237309515, 0.7320508075688772, 0.2360679774997898};
  // Lattice spacing (nearest-neighbour distance) [m]. When absent, generate_packing() calls
  // calibrate_lattice_spacing(); set it to reuse a calibration across many seeds.
  std::optional<double> lattice_spacing;
  // The calibration averages the water count over this many tetrapod realisations, drawn from
  // seeds calibration_seed, calibration_seed + 1, ... (fixed, so the spacing is the same for
  // every production seed).
  int calibration_realisations = 8;
  std::uint64_t calibration_seed = 20231;
  // Random sequential insertion gives up (and throws) after this many rejected trial placements
  // of a single tetrapod.
  int max_insertion_attempts = 100000;

  TetrapodGeometry tetrapod() const {
    return {0.5 * tetrapod_sphere_diameter, interlocking * tetrapod_sphere_diameter};
  }
  std::size_t n_surface_tetrapods() const {
    return static_cast<std::size_t>(20 * geodesic_frequency * geodesic_frequency);
  }
};

// Table 1a of the paper: d = 2.22 mm, fcc domain 2.35 mm, r2 = 30 um, D = 33.3 um, xi/D = 4.10,
// rho1 = 1723, rho2 = 997, N1 = 1196, 4v geodesic shell (320 faces), 10 shells, N2 = 20,194.
PackingRecipe paper_recipe();

// Coarse resolution lambda (SPEC 2.5): same d, domain and xi/D; r2 and D x lambda;
// N1 = round(1196 / lambda^3); geodesic frequency floor(4 / lambda) (see docs/packing.md for
// lambda where 4 / lambda is not an integer); N2 chosen so that the alginate mass fraction stays
// that of the paper preset: N2 = round(20194 N1 / 1196). lambda = 2 -> 2v, 80 faces, N1 = 150.
// Throws std::invalid_argument if the result is not a feasible recipe.
PackingRecipe coarse_recipe(double lambda);

// A smaller bead for tests and quick starts, NOT a paper preset: particles of resolution lambda,
// bead and domain diameters x diameter_ratio, N1 = round(1196 ratio^3 / lambda^3), geodesic
// frequency floor(4 ratio / lambda) (keeps the face size per tetrapod size of the paper),
// n_shells = max(1, round(10 ratio)), N2 from the mass fraction as in coarse_recipe().
// Throws std::invalid_argument if the result is not a feasible recipe (e.g. the surface shell
// alone needs more tetrapods than N1).
PackingRecipe small_bead_recipe(double lambda, double diameter_ratio);

// Throws std::invalid_argument naming the field and the rule broken.
void validate(const PackingRecipe& recipe);

struct PackingStats {
  std::size_t n_tetrapods = 0;
  std::size_t n_surface_tetrapods = 0;
  std::size_t n_water = 0;
  std::size_t n_water_sites = 0;      // fcc sites before step 4
  std::size_t n_overlap_removed = 0;  // water spheres removed in step 4
  std::size_t n_insertion_rejections = 0;
  std::vector<std::size_t> shell_tetrapod_counts;  // randomly placed tetrapods, inner -> outer
  std::vector<double> shell_radii;                 // n_shells + 1 boundaries of the shells [m]
  double surface_base_radius = 0.0;  // largest distance of a surface base sphere centre [m]
  // Smallest distance of a surface base sphere centre from an edge of its face (in the base
  // plane) [m]; >= D/2 means neighbouring surface tetrapods cannot touch.
  double surface_clearance = 0.0;

  double lattice_spacing = 0.0;  // nearest-neighbour distance of the water lattice [m]
  double lattice_gap = 0.0;      // lattice_spacing / (2 r2) - 1: the initial water gap

  double tetrapod_mass = 0.0;           // all tetrapods [kg]
  double water_mass = 0.0;              // all water meso-particles [kg]
  double alginate_mass_fraction = 0.0;  // tetrapod mass / total mass [-]
  double solid_volume = 0.0;            // all spheres [m^3]

  // Measured bead size of all spheres, see measure_bead_size().
  double bead_diameter = 0.0;
  double bead_diameter_rms = 0.0;
  // Sphere volume over the volume of the sphere of the named diameter.
  double solid_volume_fraction = 0.0;         // bead_diameter
  double solid_volume_fraction_rms = 0.0;     // bead_diameter_rms
  double solid_volume_fraction_target = 0.0;  // recipe.bead_diameter_target (d)
  // Sphere volume of the spheres whose centres lie within 3/4 of the domain radius, over that
  // ball's volume: the bulk packing density, free of the surface.
  double solid_volume_fraction_core = 0.0;
};

struct Packing {
  std::vector<Vec3> water_positions;  // [m], bead centred on the origin
  double water_radius = 0.0;
  double water_density = 0.0;
  std::vector<Vec3> tetrapod_centres;       // [m] surface shell first (face order), then shells
  std::vector<Quat> tetrapod_orientations;  // body -> space, body frame of tetrapod_offsets()
  TetrapodGeometry tetrapod;
  double tetrapod_density = 0.0;
  double domain_radius = 0.0;  // fcc domain radius [m]: where a precompaction shell starts
  PackingStats stats;
  PackingRecipe recipe;  // as used, lattice_spacing filled in
  std::uint64_t seed = 0;
};

// The lattice spacing whose water count after step 4, averaged over the recipe's calibration
// realisations, is closest to recipe.target_water_count (bisection; deterministic, independent
// of any production seed). Throws std::runtime_error if the target cannot be reached with
// non-overlapping water spheres.
double calibrate_lattice_spacing(const PackingRecipe& recipe);

// Steps 1-4 with one std::mt19937_64 seeded with `seed`. Throws std::invalid_argument for an
// invalid recipe and std::runtime_error if random sequential insertion exceeds its attempt cap
// or the surface shell overlaps itself.
Packing generate_packing(const PackingRecipe& recipe, std::uint64_t seed);

// Size of a bead given as spheres, about their volume-weighted centroid: `diameter` is twice the
// largest distance of a sphere surface from it; `diameter_rms` is the diameter of the uniform
// ball with the same second moment of volume, 2 sqrt(5/3 <|x - c|^2 + 3/5 r^2>) (exactly the
// diameter for a uniform solid ball, and less sensitive to one stray sphere than the maximum).
// Usable after precompaction and equilibration too. Throws std::invalid_argument if the spans
// differ in length or are empty.
struct BeadSize {
  Vec3 centroid;              // [m]
  double diameter = 0.0;      // [m]
  double diameter_rms = 0.0;  // [m]
  double volume = 0.0;        // total sphere volume [m^3]
};
BeadSize measure_bead_size(std::span<const Vec3> centres, std::span<const double> radii);

// Space-frame centres of all 4 N1 tetrapod spheres, tetrapod b owning entries 4b .. 4b + 3.
std::vector<Vec3> tetrapod_sphere_positions(const Packing& packing);

}  // namespace tetragel::bead
