#include "solver/bead/packing.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "solver/bead/fcc.h"
#include "solver/bead/geodesic.h"
#include "solver/bead/random.h"
#include "solver/bead/sphere_grid.h"
#include "solver/state/particles.h"

namespace tetragel::bead {

namespace {

// Table 1a of the paper.
constexpr double kPaperBeadDiameter = 2.22e-3;
constexpr double kPaperDomainDiameter = 2.35e-3;
constexpr double kPaperWaterRadius = 3.00e-5;
constexpr double kPaperTetrapodSphereDiameter = 3.33e-5;
constexpr double kPaperInterlocking = 4.10;
constexpr double kPaperTetrapodDensity = 1723.0;
constexpr double kPaperWaterDensity = 997.0;
constexpr std::size_t kPaperTetrapods = 1196;
constexpr std::size_t kPaperWater = 20194;
constexpr int kPaperGeodesicFrequency = 4;
constexpr int kPaperShells = 10;

// floor(4 / lambda) must not lose a whole step to rounding when 4 / lambda is an integer
// computed in floating point (4 / (4/3) = 2.9999999999999996).
constexpr double kFrequencyRoundingSlack = 1e-9;

// The core used for the bulk volume fraction, as a fraction of the domain radius: deep enough
// that the surface shell and the lattice edge are outside it.
constexpr double kCoreRadiusFraction = 0.75;

double base_circumradius(double xi) { return xi * std::sqrt(8.0) / 3.0; }

// A tetrapod whose centre is inside this radius fits inside the fcc domain in every orientation,
// so the random shells never have to reject an orientation because of the boundary.
double inner_region_radius(const PackingRecipe& r) {
  const TetrapodGeometry g = r.tetrapod();
  return 0.5 * r.fcc_domain_diameter - g.sphere_radius - g.circumradius;
}

std::string describe(const PackingRecipe& r) { return "PackingRecipe '" + r.label + "'"; }

[[noreturn]] void reject(const PackingRecipe& r, const std::string& field, double value,
                         const std::string& rule) {
  std::ostringstream os;
  os << describe(r) << ": " << field << " = " << value << ": " << rule;
  throw std::invalid_argument(os.str());
}

PackingRecipe recipe_at(double lambda, double diameter_ratio, std::string label) {
  if (!(lambda > 0.0) || !std::isfinite(lambda)) {
    throw std::invalid_argument("packing recipe: resolution lambda must be positive and finite");
  }
  if (!(diameter_ratio > 0.0) || !std::isfinite(diameter_ratio)) {
    throw std::invalid_argument("packing recipe: diameter ratio must be positive and finite");
  }
  PackingRecipe r;
  r.label = std::move(label);
  r.resolution = lambda;
  r.bead_diameter_target = kPaperBeadDiameter * diameter_ratio;
  r.fcc_domain_diameter = kPaperDomainDiameter * diameter_ratio;
  r.water_radius = kPaperWaterRadius * lambda;
  r.tetrapod_sphere_diameter = kPaperTetrapodSphereDiameter * lambda;
  r.interlocking = kPaperInterlocking;
  r.tetrapod_density = kPaperTetrapodDensity;
  r.water_density = kPaperWaterDensity;
  const double volume_ratio = std::pow(diameter_ratio / lambda, 3);
  r.n_tetrapods = static_cast<std::size_t>(std::llround(kPaperTetrapods * volume_ratio));
  // The paper's ratio N2 / N1 keeps the mass fraction w; dividing N2 by lambda^3 on its own would
  // shift w by the rounding of N1 (e.g. 149.5 -> 150 at lambda = 2).
  r.target_water_count = static_cast<std::size_t>(std::llround(
      static_cast<double>(kPaperWater) * static_cast<double>(r.n_tetrapods) / kPaperTetrapods));
  r.geodesic_frequency = static_cast<int>(
      std::floor(kPaperGeodesicFrequency * diameter_ratio / lambda + kFrequencyRoundingSlack));
  r.n_shells = std::max(1, static_cast<int>(std::lround(kPaperShells * diameter_ratio)));
  validate(r);
  return r;
}

std::string number(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

// Largest-remainder apportionment of `total` over weights: the exact total, each count within
// one of its exact share; ties go to the lower index so the result is reproducible.
std::vector<std::size_t> apportion(std::size_t total, const std::vector<double>& weights) {
  const double sum = std::accumulate(weights.begin(), weights.end(), 0.0);
  std::vector<std::size_t> counts(weights.size());
  std::vector<std::pair<double, std::size_t>> remainder(weights.size());
  std::size_t assigned = 0;
  for (std::size_t k = 0; k < weights.size(); ++k) {
    const double exact = static_cast<double>(total) * weights[k] / sum;
    counts[k] = static_cast<std::size_t>(std::floor(exact));
    remainder[k] = {exact - std::floor(exact), k};
    assigned += counts[k];
  }
  std::stable_sort(remainder.begin(), remainder.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  for (std::size_t m = 0; assigned < total; ++m, ++assigned) ++counts[remainder[m].second];
  return counts;
}

// The tetrapods of one realisation (steps 2 and 3), with a grid of their spheres for step 4.
struct TetrapodLayout {
  std::vector<Vec3> centres;
  std::vector<Quat> orientations;
  std::vector<std::size_t> shell_counts;
  std::vector<double> shell_radii;
  double surface_base_radius = 0.0;
  double surface_clearance = 0.0;
  std::size_t rejections = 0;
  SphereGrid grid;
};

// Where a surface tetrapod's base goes in its face, in the base plane (the plane parallel to the
// face that holds the three base sphere centres), in coordinates (t1, t2) of that plane.
struct BaseFit {
  double alpha = 0.0;     // angle of base sphere 1 from t1 (body x axis), in [0, 120) degrees
  double offset_1 = 0.0;  // base centroid relative to the face normal's foot point [m]
  double offset_2 = 0.0;
  double clearance = 0.0;  // smallest distance of a base sphere centre from a face edge [m]
};

// The largest-margin fit: over turn and in-plane position of the base triangle, maximise the
// smallest distance c of its three sphere centres from the edges of the face (the face projected
// from the origin onto the base plane). If c >= D/2 for every face, spheres on either side of a
// shared edge or corner are at least D apart (up to the few-degree tilt between neighbouring
// faces), so the shell cannot overlap itself. Simpler choices are not enough for the 4v sphere,
// whose faces differ by 1.5x in area: base centred on the face's circumcentre and pointed at its
// corners, or turned for the largest c about the circumcentre, leave the closest spheres of
// neighbouring faces 0.84 D apart at lambda = 1; this fit gives c = 0.51 D and 1.01 D.
BaseFit fit_base(const std::array<Vec3, 3>& corners, const Vec3& n, const Vec3& t1, const Vec3& t2,
                 double base_height, double rho) {
  std::array<std::array<double, 2>, 3> c{};
  for (int k = 0; k < 3; ++k) {
    const double scale = base_height / dot(corners[k], n);
    c[k] = {scale * dot(corners[k], t1), scale * dot(corners[k], t2)};
  }
  const double mid_1 = (c[0][0] + c[1][0] + c[2][0]) / 3.0;
  const double mid_2 = (c[0][1] + c[1][1] + c[2][1]) / 3.0;
  // Edge k as unit inward normal (nx, ny) and offset d: distance(p) = nx px + ny py - d.
  std::array<std::array<double, 3>, 3> edge{};
  for (int k = 0; k < 3; ++k) {
    const auto& p = c[k];
    const auto& q = c[(k + 1) % 3];
    double nx = -(q[1] - p[1]);
    double ny = q[0] - p[0];
    const double len = std::hypot(nx, ny);
    nx /= len;
    ny /= len;
    if (nx * (mid_1 - p[0]) + ny * (mid_2 - p[1]) < 0.0) {
      nx = -nx;
      ny = -ny;
    }
    edge[k] = {nx, ny, nx * p[0] + ny * p[1]};
  }
  // For a fixed turn only the worst base sphere per edge matters, which leaves three linear
  // constraints nx o1 + ny o2 - c >= d + rho max_m(-n.u_m) on (o1, o2, c); the three edge
  // normals of a triangle span the plane positively, so c is largest where all three are tight:
  // a 3x3 linear system (Cramer's rule). The turn is scanned in 1/6 degree steps: the margin is
  // piecewise smooth in it, and a step moves a base sphere by rho * 0.003 (0.4 um at lambda = 1).
  constexpr int kSteps = 720;
  BaseFit best;
  best.clearance = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < kSteps; ++i) {
    const double alpha = (2.0 * M_PI / 3.0) * i / kSteps;
    std::array<double, 3> rhs{};
    for (int k = 0; k < 3; ++k) {
      double worst = std::numeric_limits<double>::infinity();
      for (int m = 0; m < 3; ++m) {
        const double angle = alpha + 2.0 * M_PI * m / 3.0;
        worst = std::min(worst, edge[k][0] * std::cos(angle) + edge[k][1] * std::sin(angle));
      }
      rhs[k] = edge[k][2] - rho * worst;
    }
    // Rows (nx, ny, -1) . (o1, o2, c) = rhs.
    const auto det3 = [](const std::array<std::array<double, 3>, 3>& m) {
      return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
             m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
             m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    };
    std::array<std::array<double, 3>, 3> a{};
    for (int k = 0; k < 3; ++k) a[k] = {edge[k][0], edge[k][1], -1.0};
    const double det = det3(a);
    std::array<double, 3> x{};
    for (int col = 0; col < 3; ++col) {
      auto ac = a;
      for (int k = 0; k < 3; ++k) ac[k][col] = rhs[k];
      x[col] = det3(ac) / det;
    }
    if (x[2] > best.clearance) best = {alpha, x[0], x[1], x[2]};
  }
  return best;
}

// Step 2. One tetrapod per face, base parallel to the face and apex inward, its base placed by
// fit_base(); the base plane is set so that the outermost base sphere touches the domain sphere
// from inside (centre at R - D/2), the other two sit at most a few um deeper.
void place_surface_shell(const PackingRecipe& r, TetrapodLayout& layout) {
  const TetrapodGeometry g = r.tetrapod();
  const double base_radius = 0.5 * r.fcc_domain_diameter - g.sphere_radius;
  const double rho = base_circumradius(g.circumradius);
  const double nominal_height = std::sqrt(base_radius * base_radius - rho * rho);
  layout.surface_base_radius = base_radius;
  layout.surface_clearance = std::numeric_limits<double>::infinity();

  const GeodesicSphere sphere = icosahedral_geodesic_sphere(r.geodesic_frequency);
  for (std::size_t f = 0; f < sphere.n_faces(); ++f) {
    const Vec3 n = sphere.normal(f);
    const Vec3 helper = std::abs(n.x) < 0.5 ? Vec3{1.0, 0.0, 0.0} : Vec3{0.0, 1.0, 0.0};
    Vec3 t1 = cross(n, helper);
    t1 *= 1.0 / norm(t1);
    const Vec3 t2 = cross(-n, t1);  // (t1, t2, -n) is right-handed, like the body (x, y, z)
    const BaseFit fit = fit_base(sphere.corners(f), n, t1, t2, nominal_height, rho);
    layout.surface_clearance = std::min(layout.surface_clearance, fit.clearance);
    double reach2 = 0.0;  // largest squared in-plane distance of a base sphere from the axis
    for (int m = 0; m < 3; ++m) {
      const double angle = fit.alpha + 2.0 * M_PI * m / 3.0;
      const double b1 = fit.offset_1 + rho * std::cos(angle);
      const double b2 = fit.offset_2 + rho * std::sin(angle);
      reach2 = std::max(reach2, b1 * b1 + b2 * b2);
    }
    const double base_height = std::sqrt(base_radius * base_radius - reach2);
    const Vec3 ex = std::cos(fit.alpha) * t1 + std::sin(fit.alpha) * t2;
    const Vec3 ey = cross(-n, ex);
    const Quat q = quat_from_axes(ex, ey, -n);
    // Body base spheres sit at z = -xi/3, and body z maps to -n.
    const Vec3 centre =
        (base_height - g.circumradius / 3.0) * n + fit.offset_1 * t1 + fit.offset_2 * t2;
    for (const Vec3& s : tetrapod_sphere_centres(g, centre, q)) {
      if (layout.grid.overlaps(s, g.sphere_radius)) {
        throw std::runtime_error(describe(r) + ": surface shell tetrapods overlap (face " +
                                 std::to_string(f) + " of " + std::to_string(sphere.n_faces()) +
                                 "): geodesic_frequency " + std::to_string(r.geodesic_frequency) +
                                 " makes the faces too small for tetrapods of " + "circumradius " +
                                 number(g.circumradius) + " m; lower the frequency");
      }
    }
    for (const Vec3& s : tetrapod_sphere_centres(g, centre, q)) {
      layout.grid.insert(s, g.sphere_radius);
    }
    layout.centres.push_back(centre);
    layout.orientations.push_back(q);
  }
}

// Step 3: random sequential insertion, shell by shell from the centre outward.
void place_random_shells(const PackingRecipe& r, PackingRng& rng, TetrapodLayout& layout) {
  const TetrapodGeometry g = r.tetrapod();
  const double r_inner = inner_region_radius(r);
  const double r_sphere_max = 0.5 * r.fcc_domain_diameter - g.sphere_radius;
  layout.shell_radii.resize(r.n_shells + 1);
  std::vector<double> shell_volume(r.n_shells);
  for (int k = 0; k <= r.n_shells; ++k) layout.shell_radii[k] = r_inner * k / r.n_shells;
  for (int k = 0; k < r.n_shells; ++k) {
    shell_volume[k] = std::pow(layout.shell_radii[k + 1], 3) - std::pow(layout.shell_radii[k], 3);
  }
  const std::size_t n_random = r.n_tetrapods - r.n_surface_tetrapods();
  layout.shell_counts = apportion(n_random, shell_volume);

  for (int k = 0; k < r.n_shells; ++k) {
    for (std::size_t m = 0; m < layout.shell_counts[k]; ++m) {
      int attempts = 0;
      while (true) {
        const Vec3 centre = rng.point_in_shell(layout.shell_radii[k], layout.shell_radii[k + 1]);
        const Quat q = rng.rotation();
        const auto spheres = tetrapod_sphere_centres(g, centre, q);
        const bool fits = std::all_of(spheres.begin(), spheres.end(), [&](const Vec3& s) {
          return norm(s) <= r_sphere_max && !layout.grid.overlaps(s, g.sphere_radius);
        });
        if (fits) {
          for (const Vec3& s : spheres) layout.grid.insert(s, g.sphere_radius);
          layout.centres.push_back(centre);
          layout.orientations.push_back(q);
          break;
        }
        ++layout.rejections;
        if (++attempts >= r.max_insertion_attempts) {
          throw std::runtime_error(
              describe(r) + ": random sequential insertion failed: tetrapod " +
              std::to_string(m + 1) + " of " + std::to_string(layout.shell_counts[k]) +
              " in shell " + std::to_string(k + 1) + " of " + std::to_string(r.n_shells) +
              " (r in [" + number(layout.shell_radii[k]) + ", " +
              number(layout.shell_radii[k + 1]) + "] m) found no free place in " +
              std::to_string(r.max_insertion_attempts) +
              " attempts (max_insertion_attempts); the recipe packs too many tetrapods");
        }
      }
    }
  }
}

TetrapodLayout place_tetrapods(const PackingRecipe& r, PackingRng& rng) {
  const TetrapodGeometry g = r.tetrapod();
  // One grid serves both tests: tetrapod-tetrapod (range D) and water-tetrapod (range r2 + D/2).
  // Cells of twice the longer range make a query meet about 8 cells; of the sizes 1x, 2x and 3x
  // the range this was the fastest calibration at lambda = 1.
  const double cell = 2.0 * std::max(2.0 * g.sphere_radius, g.sphere_radius + r.water_radius);
  TetrapodLayout layout{{}, {}, {}, {}, 0.0, 0.0, 0, SphereGrid(0.5 * r.fcc_domain_diameter, cell)};
  layout.centres.reserve(r.n_tetrapods);
  layout.orientations.reserve(r.n_tetrapods);
  place_surface_shell(r, layout);
  place_random_shells(r, rng, layout);
  return layout;
}

// Water centres stay inside the domain sphere with their whole volume.
double water_site_radius(const PackingRecipe& r) {
  return 0.5 * r.fcc_domain_diameter - r.water_radius;
}

std::size_t count_free_sites(const PackingRecipe& r, double spacing, const SphereGrid& grid) {
  std::size_t n = 0;
  for_each_fcc_site(spacing, water_site_radius(r), r.lattice_shift, [&](const Vec3& p) {
    if (!grid.overlaps(p, r.water_radius)) ++n;
  });
  return n;
}

}  // namespace

PackingRecipe paper_recipe() {
  PackingRecipe r = recipe_at(1.0, 1.0, "paper Table 1a (lambda = 1)");
  return r;
}

PackingRecipe coarse_recipe(double lambda) {
  return recipe_at(lambda, 1.0, "coarse resolution lambda = " + number(lambda) + " of Table 1a");
}

PackingRecipe small_bead_recipe(double lambda, double diameter_ratio) {
  return recipe_at(lambda, diameter_ratio,
                   "small test bead, NOT a paper preset: diameters x " + number(diameter_ratio) +
                       " of Table 1a, lambda = " + number(lambda));
}

void validate(const PackingRecipe& r) {
  const auto positive = [&](const char* field, double v) {
    if (!(v > 0.0) || !std::isfinite(v)) reject(r, field, v, "must be positive and finite");
  };
  positive("resolution", r.resolution);
  positive("bead_diameter_target", r.bead_diameter_target);
  positive("fcc_domain_diameter", r.fcc_domain_diameter);
  positive("water_radius", r.water_radius);
  positive("tetrapod_sphere_diameter", r.tetrapod_sphere_diameter);
  positive("interlocking", r.interlocking);
  positive("tetrapod_density", r.tetrapod_density);
  positive("water_density", r.water_density);
  // Edge xi sqrt(8/3) >= D: the four spheres of one tetrapod must not overlap each other.
  if (r.interlocking < std::sqrt(3.0 / 8.0)) {
    reject(r, "interlocking", r.interlocking,
           "must be >= sqrt(3/8) = 0.612 so that a tetrapod's own spheres do not overlap");
  }
  if (r.n_tetrapods == 0) reject(r, "n_tetrapods", 0, "must be >= 1");
  if (r.target_water_count == 0) reject(r, "target_water_count", 0, "must be >= 1");
  if (r.geodesic_frequency < 1) {
    reject(r, "geodesic_frequency", r.geodesic_frequency,
           "must be >= 1 (for coarse_recipe: floor(4 / lambda) >= 1, i.e. lambda <= 4)");
  }
  if (r.n_shells < 1) reject(r, "n_shells", r.n_shells, "must be >= 1");
  if (r.n_surface_tetrapods() > r.n_tetrapods) {
    reject(r, "n_tetrapods", static_cast<double>(r.n_tetrapods),
           "is smaller than the surface shell alone (20 f^2 = " +
               std::to_string(r.n_surface_tetrapods()) + " tetrapods for geodesic_frequency " +
               std::to_string(r.geodesic_frequency) + ")");
  }
  const TetrapodGeometry g = r.tetrapod();
  if (0.5 * r.fcc_domain_diameter - g.sphere_radius <= base_circumradius(g.circumradius)) {
    reject(
        r, "fcc_domain_diameter", r.fcc_domain_diameter,
        "is too small to hold a surface tetrapod of circumradius " + number(g.circumradius) + " m");
  }
  if (r.n_tetrapods > r.n_surface_tetrapods() && inner_region_radius(r) <= 0.0) {
    reject(r, "fcc_domain_diameter", r.fcc_domain_diameter,
           "leaves no room for randomly placed tetrapods (domain radius - D/2 - xi <= 0)");
  }
  if (r.water_radius >= 0.5 * r.fcc_domain_diameter) {
    reject(r, "water_radius", r.water_radius, "must be smaller than the domain radius");
  }
  if (r.lattice_spacing && !(*r.lattice_spacing >= 2.0 * r.water_radius)) {
    reject(r, "lattice_spacing", *r.lattice_spacing,
           "must be >= 2 water_radius (water spheres may not overlap)");
  }
  if (r.calibration_realisations < 1) {
    reject(r, "calibration_realisations", r.calibration_realisations, "must be >= 1");
  }
  if (r.max_insertion_attempts < 1) {
    reject(r, "max_insertion_attempts", r.max_insertion_attempts, "must be >= 1");
  }
}

double calibrate_lattice_spacing(const PackingRecipe& recipe) {
  validate(recipe);
  std::vector<SphereGrid> grids;
  for (int k = 0; k < recipe.calibration_realisations; ++k) {
    PackingRng rng(recipe.calibration_seed + static_cast<std::uint64_t>(k));
    grids.push_back(std::move(place_tetrapods(recipe, rng).grid));
  }
  // Compare sums over the realisations with K * target: integers, no rounding of the mean.
  const auto total = [&](double spacing) {
    std::size_t n = 0;
    for (const SphereGrid& grid : grids) n += count_free_sites(recipe, spacing, grid);
    return n;
  };
  const std::size_t wanted =
      recipe.target_water_count * static_cast<std::size_t>(recipe.calibration_realisations);

  double lo = 2.0 * recipe.water_radius;
  std::size_t total_lo = total(lo);
  if (total_lo < wanted) {
    throw std::runtime_error(
        describe(recipe) + ": target_water_count " + std::to_string(recipe.target_water_count) +
        " is unreachable: even with touching water spheres (fcc spacing 2 r2) only " +
        number(static_cast<double>(total_lo) / recipe.calibration_realisations) +
        " remain on average after removing those that overlap tetrapods");
  }
  // First guess: the spacing at which the lattice alone (before removal) holds the target; the
  // removal only lowers the count, so the crossing lies below it.
  const double site_radius = water_site_radius(recipe);
  double hi =
      std::cbrt(4.0 * sphere_volume(site_radius) / recipe.target_water_count) / std::sqrt(2.0);
  hi = std::max(hi, 1.5 * lo);
  std::size_t total_hi = total(hi);
  while (total_hi >= wanted) {
    hi *= 1.25;
    total_hi = total(hi);
  }
  // The count is a step function of the spacing (and, because removal depends on where the
  // sites land, not strictly monotone), nearly linear on the scale of the bracket: interpolate
  // (falling back to bisection when the interpolate hugs an end), stop at an exact match or when
  // the bracket is below kRelativeTolerance (sites then move by < 1e-4 r2), keep the closer side.
  constexpr double kRelativeTolerance = 1e-7;
  while (hi - lo > kRelativeTolerance * hi) {
    const double above = static_cast<double>(total_lo - wanted);
    const double below = static_cast<double>(wanted - total_hi);
    double mid = lo + (hi - lo) * above / (above + below);
    if (!(mid > lo + 0.05 * (hi - lo) && mid < hi - 0.05 * (hi - lo))) mid = 0.5 * (lo + hi);
    const std::size_t t = total(mid);
    if (t == wanted) return mid;
    if (t > wanted) {
      lo = mid;
      total_lo = t;
    } else {
      hi = mid;
      total_hi = t;
    }
  }
  return (total_lo - wanted <= wanted - total_hi) ? lo : hi;
}

Packing generate_packing(const PackingRecipe& recipe, std::uint64_t seed) {
  validate(recipe);
  Packing p;
  p.recipe = recipe;
  p.recipe.lattice_spacing =
      recipe.lattice_spacing ? *recipe.lattice_spacing : calibrate_lattice_spacing(recipe);
  p.seed = seed;
  p.tetrapod = recipe.tetrapod();
  p.water_radius = recipe.water_radius;
  p.water_density = recipe.water_density;
  p.tetrapod_density = recipe.tetrapod_density;
  p.domain_radius = 0.5 * recipe.fcc_domain_diameter;

  PackingRng rng(seed);
  TetrapodLayout layout = place_tetrapods(recipe, rng);
  p.tetrapod_centres = std::move(layout.centres);
  p.tetrapod_orientations = std::move(layout.orientations);

  PackingStats& s = p.stats;
  const double spacing = *p.recipe.lattice_spacing;
  for_each_fcc_site(spacing, water_site_radius(recipe), recipe.lattice_shift,
                    [&](const Vec3& site) {
                      ++s.n_water_sites;
                      if (layout.grid.overlaps(site, recipe.water_radius)) {
                        ++s.n_overlap_removed;
                      } else {
                        p.water_positions.push_back(site);
                      }
                    });

  s.n_tetrapods = p.tetrapod_centres.size();
  s.n_surface_tetrapods = recipe.n_surface_tetrapods();
  s.n_water = p.water_positions.size();
  s.n_insertion_rejections = layout.rejections;
  s.shell_tetrapod_counts = std::move(layout.shell_counts);
  s.shell_radii = std::move(layout.shell_radii);
  s.surface_base_radius = layout.surface_base_radius;
  s.surface_clearance = layout.surface_clearance;
  s.lattice_spacing = spacing;
  s.lattice_gap = spacing / (2.0 * recipe.water_radius) - 1.0;

  const double v_tetrapod_sphere = sphere_volume(p.tetrapod.sphere_radius);
  const double v_water = sphere_volume(p.water_radius);
  const double v_tetrapods = 4.0 * static_cast<double>(s.n_tetrapods) * v_tetrapod_sphere;
  const double v_waters = static_cast<double>(s.n_water) * v_water;
  s.tetrapod_mass = recipe.tetrapod_density * v_tetrapods;
  s.water_mass = recipe.water_density * v_waters;
  s.alginate_mass_fraction = s.tetrapod_mass / (s.tetrapod_mass + s.water_mass);
  s.solid_volume = v_tetrapods + v_waters;

  std::vector<Vec3> centres = p.water_positions;
  std::vector<double> radii(centres.size(), p.water_radius);
  for (const Vec3& x : tetrapod_sphere_positions(p)) {
    centres.push_back(x);
    radii.push_back(p.tetrapod.sphere_radius);
  }
  const BeadSize size = measure_bead_size(centres, radii);
  s.bead_diameter = size.diameter;
  s.bead_diameter_rms = size.diameter_rms;
  s.solid_volume_fraction = s.solid_volume / sphere_volume(0.5 * s.bead_diameter);
  s.solid_volume_fraction_rms = s.solid_volume / sphere_volume(0.5 * s.bead_diameter_rms);
  s.solid_volume_fraction_target =
      s.solid_volume / sphere_volume(0.5 * recipe.bead_diameter_target);
  const double core_radius = kCoreRadiusFraction * p.domain_radius;
  double core_volume = 0.0;
  for (std::size_t i = 0; i < centres.size(); ++i) {
    if (norm(centres[i]) < core_radius) core_volume += sphere_volume(radii[i]);
  }
  s.solid_volume_fraction_core = core_volume / sphere_volume(core_radius);
  return p;
}

BeadSize measure_bead_size(std::span<const Vec3> centres, std::span<const double> radii) {
  if (centres.size() != radii.size() || centres.empty()) {
    throw std::invalid_argument("measure_bead_size: need one radius per centre, at least one");
  }
  BeadSize size;
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const double v = sphere_volume(radii[i]);
    size.volume += v;
    size.centroid += v * centres[i];
  }
  size.centroid *= 1.0 / size.volume;
  double max_extent = 0.0;
  double second_moment = 0.0;  // volume-weighted, each sphere's own 3/5 r^2 included
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const double d = norm(centres[i] - size.centroid);
    max_extent = std::max(max_extent, d + radii[i]);
    second_moment += sphere_volume(radii[i]) * (d * d + 0.6 * radii[i] * radii[i]);
  }
  size.diameter = 2.0 * max_extent;
  size.diameter_rms = 2.0 * std::sqrt(5.0 / 3.0 * second_moment / size.volume);
  return size;
}

std::vector<Vec3> tetrapod_sphere_positions(const Packing& packing) {
  std::vector<Vec3> out;
  out.reserve(4 * packing.tetrapod_centres.size());
  for (std::size_t b = 0; b < packing.tetrapod_centres.size(); ++b) {
    for (const Vec3& s : tetrapod_sphere_centres(packing.tetrapod, packing.tetrapod_centres[b],
                                                 packing.tetrapod_orientations[b])) {
      out.push_back(s);
    }
  }
  return out;
}

}  // namespace tetragel::bead
