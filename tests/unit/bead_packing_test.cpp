// The bead packing generator (SPEC 2.3 steps 1-4) against Table 1a of the paper and against
// brute-force geometry checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "solver/bead/fcc.h"
#include "solver/bead/geodesic.h"
#include "solver/bead/packing.h"

namespace tetragel::bead {
namespace {

constexpr int kSeeds = 5;

double sphere_volume(double r) { return 4.0 / 3.0 * M_PI * r * r * r; }

// Paper preset and lambda = 2, seeds 1..5, each calibrated once (~0.7 s and ~0.1 s).
struct Realisations {
  PackingRecipe recipe;
  std::vector<Packing> packings;
};

Realisations make_realisations(double lambda) {
  Realisations r;
  r.recipe = lambda == 1.0 ? paper_recipe() : coarse_recipe(lambda);
  r.recipe.lattice_spacing = calibrate_lattice_spacing(r.recipe);
  for (int seed = 1; seed <= kSeeds; ++seed) r.packings.push_back(generate_packing(r.recipe, seed));
  return r;
}

// Built on first use only: ctest runs every test in its own process.
const Realisations& realisations(double lambda) {
  if (lambda == 1.0) {
    static const Realisations paper = make_realisations(1.0);
    return paper;
  }
  static const Realisations coarse = make_realisations(2.0);
  return coarse;
}

bool any_overlap_brute_force(const std::vector<Vec3>& a, double ra, const std::vector<Vec3>& b,
                             double rb, const std::vector<int>* group = nullptr) {
  // All pairs; entries of the same group (a tetrapod's own spheres) are skipped.
  const double reach2 = (ra + rb) * (ra + rb);
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t j = (group ? i + 1 : 0); j < b.size(); ++j) {
      if (group && (*group)[i] == (*group)[j]) continue;
      if (norm2(a[i] - b[j]) < reach2) return true;
    }
  }
  return false;
}

TEST(BeadRecipe, PaperPresetIsTable1a) {
  const PackingRecipe r = paper_recipe();
  EXPECT_EQ(r.bead_diameter_target, 2.22e-3);
  EXPECT_EQ(r.fcc_domain_diameter, 2.35e-3);
  EXPECT_EQ(r.water_radius, 3.00e-5);
  EXPECT_EQ(r.tetrapod_sphere_diameter, 3.33e-5);
  EXPECT_EQ(r.interlocking, 4.10);
  EXPECT_EQ(r.tetrapod_density, 1723.0);
  EXPECT_EQ(r.water_density, 997.0);
  EXPECT_EQ(r.n_tetrapods, 1196u);
  EXPECT_EQ(r.geodesic_frequency, 4);
  EXPECT_EQ(r.n_surface_tetrapods(), 320u);
  EXPECT_EQ(r.n_shells, 10);
  EXPECT_EQ(r.target_water_count, 20194u);
  EXPECT_EQ(r.resolution, 1.0);
  EXPECT_FALSE(r.lattice_spacing.has_value());
  EXPECT_DOUBLE_EQ(r.tetrapod().circumradius, 4.10 * 3.33e-5);
  // The generic lattice shift that bead_fcc_test checks for ties.
  EXPECT_EQ(r.lattice_shift.x, std::sqrt(2.0) - 1.0);
  EXPECT_EQ(r.lattice_shift.y, std::sqrt(3.0) - 1.0);
  EXPECT_EQ(r.lattice_shift.z, std::sqrt(5.0) - 2.0);
}

TEST(BeadRecipe, CoarseLambdaTwo) {
  const PackingRecipe r = coarse_recipe(2.0);
  EXPECT_EQ(r.bead_diameter_target, 2.22e-3);
  EXPECT_EQ(r.fcc_domain_diameter, 2.35e-3);
  EXPECT_DOUBLE_EQ(r.water_radius, 6.00e-5);
  EXPECT_DOUBLE_EQ(r.tetrapod_sphere_diameter, 6.66e-5);
  EXPECT_EQ(r.interlocking, 4.10);
  EXPECT_EQ(r.n_tetrapods, 150u);  // 1196 / 8 = 149.5, rounded half up
  EXPECT_EQ(r.geodesic_frequency, 2);
  EXPECT_EQ(r.n_surface_tetrapods(), 80u);
  EXPECT_EQ(r.n_shells, 10);
  EXPECT_EQ(r.target_water_count, 2533u);  // 20194 * 150 / 1196 = 2532.7: keeps w
}

TEST(BeadRecipe, NonIntegerFourOverLambdaRoundsTheFrequencyDown) {
  EXPECT_EQ(coarse_recipe(1.5).geodesic_frequency, 2);        // 4 / 1.5 = 2.67
  EXPECT_EQ(coarse_recipe(4.0 / 3.0).geodesic_frequency, 3);  // 2.9999999999999996 in doubles
  EXPECT_EQ(coarse_recipe(3.0).geodesic_frequency, 1);
  EXPECT_EQ(coarse_recipe(1.5).n_tetrapods, 354u);  // 1196 / 3.375 = 354.4
}

TEST(BeadRecipe, InfeasibleResolutionsAreRejectedWithTheRule) {
  // lambda = 4: 1v shell of 20 faces but N1 = round(18.7) = 19.
  try {
    coarse_recipe(4.0);
    FAIL() << "lambda = 4 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("n_tetrapods"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("surface shell"), std::string::npos) << e.what();
  }
  // lambda = 5: floor(0.8) = 0.
  try {
    coarse_recipe(5.0);
    FAIL() << "lambda = 5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("geodesic_frequency"), std::string::npos) << e.what();
  }
  EXPECT_THROW(coarse_recipe(0.0), std::invalid_argument);
  EXPECT_THROW(coarse_recipe(-1.0), std::invalid_argument);
}

TEST(BeadRecipe, ValidationNamesTheField) {
  const auto message = [](PackingRecipe r) {
    try {
      validate(r);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  PackingRecipe r = paper_recipe();
  r.lattice_spacing = 1.9 * r.water_radius;
  EXPECT_NE(message(r).find("lattice_spacing"), std::string::npos) << message(r);
  r = paper_recipe();
  r.interlocking = 0.5;
  EXPECT_NE(message(r).find("interlocking"), std::string::npos) << message(r);
  r = paper_recipe();
  r.water_density = 0.0;
  EXPECT_NE(message(r).find("water_density"), std::string::npos) << message(r);
  r = paper_recipe();
  r.n_shells = 0;
  EXPECT_NE(message(r).find("n_shells"), std::string::npos) << message(r);
  r = paper_recipe();
  r.fcc_domain_diameter = 3e-4;
  EXPECT_NE(message(r).find("fcc_domain_diameter"), std::string::npos) << message(r);
  EXPECT_EQ(message(paper_recipe()), "accepted");
}

TEST(BeadPacking, PaperPresetReproducesTable1a) {
  // Paper: N1 = 1196, N2 = 20,231 +- 61 and w = 6.54 +- 0.02 wt.% over 20 seeds. Here the
  // per-seed spread of N2 is 0.17% (seeds 1-40: s = 34), so 1% is 6 s; w's spread is
  // 0.010 wt.%, so 0.1 wt.% is 10 s (docs/packing.md).
  for (const Packing& p : realisations(1.0).packings) {
    SCOPED_TRACE("seed " + std::to_string(p.seed));
    EXPECT_EQ(p.stats.n_tetrapods, 1196u);
    EXPECT_EQ(p.tetrapod_centres.size(), 1196u);
    EXPECT_EQ(p.tetrapod_orientations.size(), 1196u);
    EXPECT_EQ(p.stats.n_surface_tetrapods, 320u);
    EXPECT_NEAR(static_cast<double>(p.stats.n_water) / 20231.0, 1.0, 0.01);
    EXPECT_NEAR(100.0 * p.stats.alginate_mass_fraction, 6.54, 0.1);
    EXPECT_EQ(p.stats.n_water, p.water_positions.size());
    EXPECT_EQ(p.stats.n_water + p.stats.n_overlap_removed, p.stats.n_water_sites);
  }
}

TEST(BeadPacking, CoarseLambdaTwo) {
  // N2 per-seed spread at lambda = 2 is 0.5% (seeds 1-40: s = 13 of 2533), so 2% is 4 s; w's
  // spread is 0.031 wt.%, so 0.1 wt.% is 3 s (docs/packing.md).
  for (const Packing& p : realisations(2.0).packings) {
    SCOPED_TRACE("seed " + std::to_string(p.seed));
    EXPECT_EQ(p.stats.n_tetrapods, 150u);
    EXPECT_EQ(p.stats.n_surface_tetrapods, 80u);
    EXPECT_NEAR(static_cast<double>(p.stats.n_water) / 2533.0, 1.0, 0.02);
    EXPECT_NEAR(100.0 * p.stats.alginate_mass_fraction, 6.54, 0.1);
  }
}

TEST(BeadPacking, StatsAreConsistentWithTheParticles) {
  for (double lambda : {1.0, 2.0}) {
    const Packing& p = realisations(lambda).packings.front();
    const PackingRecipe& r = realisations(lambda).recipe;
    const double vt = 4.0 * sphere_volume(p.tetrapod.sphere_radius) * p.tetrapod_centres.size();
    const double vw = sphere_volume(p.water_radius) * p.water_positions.size();
    const double mt = r.tetrapod_density * vt, mw = r.water_density * vw;
    EXPECT_NEAR(p.stats.alginate_mass_fraction, mt / (mt + mw), 1e-14);
    EXPECT_NEAR(p.stats.solid_volume / (vt + vw), 1.0, 1e-14);
    EXPECT_EQ(p.stats.lattice_spacing, *r.lattice_spacing);
    EXPECT_EQ(*p.recipe.lattice_spacing, *r.lattice_spacing);
    EXPECT_NEAR(p.stats.lattice_gap, p.stats.lattice_spacing / (2 * p.water_radius) - 1, 1e-15);
    EXPECT_NEAR(p.stats.solid_volume_fraction,
                (vt + vw) / sphere_volume(0.5 * p.stats.bead_diameter), 1e-14);
    EXPECT_NEAR(p.stats.solid_volume_fraction_target,
                (vt + vw) / sphere_volume(0.5 * r.bead_diameter_target), 1e-14);
    // Everything was placed inside the fcc domain, so measured about a centroid near the centre
    // the bead is about the domain's size: within two water diameters of it.
    EXPECT_NEAR(p.stats.bead_diameter, r.fcc_domain_diameter, 4 * p.water_radius);
    EXPECT_NEAR(p.stats.bead_diameter_rms, r.fcc_domain_diameter, 4 * p.water_radius);
  }
}

TEST(BeadPacking, NoTetrapodOverlapsAnother) {
  // Brute force over all pairs of spheres of different tetrapods (independent of the grid).
  for (double lambda : {1.0, 2.0}) {
    for (const Packing& p : realisations(lambda).packings) {
      const std::vector<Vec3> s = tetrapod_sphere_positions(p);
      std::vector<int> owner(s.size());
      for (std::size_t i = 0; i < s.size(); ++i) owner[i] = static_cast<int>(i / 4);
      EXPECT_FALSE(
          any_overlap_brute_force(s, p.tetrapod.sphere_radius, s, p.tetrapod.sphere_radius, &owner))
          << "lambda " << lambda << " seed " << p.seed;
    }
  }
}

TEST(BeadPacking, WaterIsExactlyTheLatticeSitesFreeOfTetrapods) {
  // Step 4 by brute force: re-create the lattice and keep every site that overlaps no tetrapod
  // sphere. The result must be the packing's water, in the same order: nothing overlapping was
  // kept and nothing free was removed. One seed at lambda = 1 (27k x 4.8k pairs), all at 2.
  for (double lambda : {1.0, 2.0}) {
    const auto& all = realisations(lambda).packings;
    for (std::size_t k = 0; k < (lambda == 1.0 ? 1u : all.size()); ++k) {
      const Packing& p = all[k];
      const std::vector<Vec3> spheres = tetrapod_sphere_positions(p);
      const double reach2 = std::pow(p.water_radius + p.tetrapod.sphere_radius, 2);
      std::vector<Vec3> kept;
      for (const Vec3& site :
           fcc_sites_in_ball(*p.recipe.lattice_spacing, p.domain_radius - p.water_radius,
                             p.recipe.lattice_shift)) {
        const bool hit = std::any_of(spheres.begin(), spheres.end(),
                                     [&](const Vec3& s) { return norm2(s - site) < reach2; });
        if (!hit) kept.push_back(site);
      }
      ASSERT_EQ(kept.size(), p.water_positions.size()) << "lambda " << lambda;
      EXPECT_EQ(std::memcmp(kept.data(), p.water_positions.data(), kept.size() * sizeof(Vec3)), 0);
      EXPECT_GE(p.stats.lattice_spacing, 2.0 * p.water_radius);  // water never overlaps water
    }
  }
}

TEST(BeadPacking, EverySphereInsideTheDomain) {
  for (double lambda : {1.0, 2.0}) {
    const Packing& p = realisations(lambda).packings.back();
    const double slack = 1e-12 * p.domain_radius;
    for (const Vec3& w : p.water_positions) {
      EXPECT_LE(norm(w) + p.water_radius, p.domain_radius + slack);
    }
    for (const Vec3& s : tetrapod_sphere_positions(p)) {
      EXPECT_LE(norm(s) + p.tetrapod.sphere_radius, p.domain_radius + slack);
    }
  }
}

TEST(BeadPacking, SurfaceShellOnePerFaceBaseParallelApexInward) {
  for (double lambda : {1.0, 2.0}) {
    const Packing& p = realisations(lambda).packings.front();
    const GeodesicSphere g = icosahedral_geodesic_sphere(p.recipe.geodesic_frequency);
    const double a = p.tetrapod.sphere_radius, xi = p.tetrapod.circumradius;
    ASSERT_EQ(g.n_faces(), p.stats.n_surface_tetrapods);
    const std::vector<Vec3> s = tetrapod_sphere_positions(p);
    double outermost = 0.0, innermost_base = 1.0;
    for (std::size_t f = 0; f < g.n_faces(); ++f) {
      const Vec3& apex = s[4 * f];
      const Vec3 base_mid = (s[4 * f + 1] + s[4 * f + 2] + s[4 * f + 3]) * (1.0 / 3.0);
      // Base plane normal parallel to the face normal (to rounding).
      Vec3 bn = cross(s[4 * f + 2] - s[4 * f + 1], s[4 * f + 3] - s[4 * f + 1]);
      bn *= 1.0 / norm(bn);
      EXPECT_NEAR(std::abs(dot(bn, g.normal(f))), 1.0, 1e-12) << "face " << f;
      // Apex inward: from the base centre toward the bead centre along -normal, 4 xi / 3 deep.
      EXPECT_LT(norm(apex - (base_mid - (4.0 * xi / 3.0) * g.normal(f))), 1e-12 * xi);
      EXPECT_LT(norm(apex), norm(base_mid));
      // The face's tetrapod: its base centre lies over this face (the normal's foot region).
      EXPECT_GT(dot(base_mid * (1.0 / norm(base_mid)), g.normal(f)), 0.999);
      for (int m = 1; m < 4; ++m) {
        outermost = std::max(outermost, norm(s[4 * f + m]));
        innermost_base = std::min(innermost_base, norm(s[4 * f + m]));
      }
    }
    // The outermost base sphere of each tetrapod touches the domain from inside; the fit's
    // in-plane shift sinks the other two by a small fraction of D (measured < 0.25 D).
    EXPECT_NEAR(outermost, p.domain_radius - a, 1e-12 * p.domain_radius);
    EXPECT_GT(innermost_base, p.domain_radius - a - 0.25 * 2 * a);
    // Largest-margin placement keeps every base sphere at least D/2 from its face's edges.
    EXPECT_GE(p.stats.surface_clearance, a) << "lambda " << lambda;
  }
}

TEST(BeadPacking, ShellsHoldEqualTetrapodVolumeFractions) {
  // Count per shell = largest-remainder share of the shell volume: every shell within one
  // tetrapod of N_random V_k / V (the tolerance of rounding; relative to the volume fraction
  // that is 1 / (expected count): 114% in the innermost of the 10 equal-thickness shells at
  // lambda = 1, whose exact share is 0.88 tetrapods, and below 2% in the outer five). The counts
  // are re-measured by binning the centres of the random tetrapods.
  for (double lambda : {1.0, 2.0}) {
    const Packing& p = realisations(lambda).packings.front();
    const auto& radii = p.stats.shell_radii;
    const int n_shells = p.recipe.n_shells;
    ASSERT_EQ(radii.size(), static_cast<std::size_t>(n_shells + 1));
    const std::size_t n_random = p.stats.n_tetrapods - p.stats.n_surface_tetrapods;
    std::vector<std::size_t> binned(n_shells, 0);
    for (std::size_t b = p.stats.n_surface_tetrapods; b < p.tetrapod_centres.size(); ++b) {
      const double r = norm(p.tetrapod_centres[b]);
      const auto k = std::upper_bound(radii.begin(), radii.end(), r) - radii.begin() - 1;
      ASSERT_GE(k, 0);
      ASSERT_LT(k, n_shells);
      ++binned[k];
    }
    const double total_volume = std::pow(radii.back(), 3);
    for (int k = 0; k < n_shells; ++k) {
      const double exact =
          n_random * (std::pow(radii[k + 1], 3) - std::pow(radii[k], 3)) / total_volume;
      EXPECT_EQ(binned[k], p.stats.shell_tetrapod_counts[k]) << "shell " << k;
      EXPECT_LT(std::abs(static_cast<double>(binned[k]) - exact), 1.0) << "shell " << k;
    }
  }
}

TEST(BeadPacking, RandomOrientationsAreIsotropic) {
  // The body z axis of the 876 randomly placed tetrapods, uniform on the sphere: each mean
  // component has standard error sqrt(1/3 / 876) = 0.0195; 5 standard errors.
  const Packing& p = realisations(1.0).packings.front();
  Vec3 mean;
  double n = 0;
  for (std::size_t b = p.stats.n_surface_tetrapods; b < p.tetrapod_orientations.size(); ++b) {
    mean += rotate(p.tetrapod_orientations[b], {0.0, 0.0, 1.0});
    n += 1;
  }
  mean *= 1.0 / n;
  const double bound = 5.0 * std::sqrt(1.0 / 3.0 / n);
  EXPECT_LT(std::abs(mean.x), bound);
  EXPECT_LT(std::abs(mean.y), bound);
  EXPECT_LT(std::abs(mean.z), bound);
}

TEST(BeadPacking, SameSeedIsBitIdenticalDifferentSeedsDiffer) {
  const PackingRecipe& r = realisations(1.0).recipe;
  const Packing& a = realisations(1.0).packings[2];
  const Packing b = generate_packing(r, a.seed);
  const auto same_bytes = [](const auto& x, const auto& y) {
    return x.size() == y.size() &&
           std::memcmp(x.data(), y.data(), x.size() * sizeof(x.front())) == 0;
  };
  EXPECT_TRUE(same_bytes(a.water_positions, b.water_positions));
  EXPECT_TRUE(same_bytes(a.tetrapod_centres, b.tetrapod_centres));
  EXPECT_TRUE(same_bytes(a.tetrapod_orientations, b.tetrapod_orientations));
  EXPECT_EQ(std::memcmp(&a.stats.bead_diameter, &b.stats.bead_diameter, sizeof(double)), 0);

  const Packing& c = realisations(1.0).packings[3];
  EXPECT_FALSE(same_bytes(a.water_positions, c.water_positions));
  // The surface shell is deterministic; the random tetrapods all differ.
  std::size_t equal = 0;
  for (std::size_t i = a.stats.n_surface_tetrapods; i < a.tetrapod_centres.size(); ++i) {
    equal += std::memcmp(&a.tetrapod_centres[i], &c.tetrapod_centres[i], sizeof(Vec3)) == 0;
  }
  EXPECT_EQ(equal, 0u);
}

TEST(BeadPacking, CalibrationIsDeterministicAndMeetsItsTarget) {
  const PackingRecipe r = coarse_recipe(2.0);
  const double s1 = calibrate_lattice_spacing(r);
  const double s2 = calibrate_lattice_spacing(r);
  EXPECT_EQ(std::memcmp(&s1, &s2, sizeof(double)), 0);
  EXPECT_EQ(s1, *realisations(2.0).recipe.lattice_spacing);
  // Over the calibration realisations themselves the mean count is the target to within half
  // a site (the count moves one site at a time thanks to the generic lattice shift).
  PackingRecipe fixed = r;
  fixed.lattice_spacing = s1;
  double total = 0.0;
  for (int k = 0; k < r.calibration_realisations; ++k) {
    total += generate_packing(fixed, r.calibration_seed + k).stats.n_water;
  }
  EXPECT_NEAR(total / r.calibration_realisations, r.target_water_count, 0.5);
  // generate_packing without a spacing calibrates by itself, to the same value.
  EXPECT_EQ(generate_packing(r, 1).stats.lattice_spacing, s1);
}

TEST(BeadPacking, SmallTestBeadIsLabelledAndKeepsTheMassFraction) {
  const PackingRecipe r = small_bead_recipe(1.0, 0.5);
  EXPECT_NE(r.label.find("NOT a paper preset"), std::string::npos);
  EXPECT_EQ(r.n_tetrapods, 150u);  // 1196 / 8
  EXPECT_EQ(r.geodesic_frequency, 2);
  EXPECT_EQ(r.n_shells, 5);
  EXPECT_DOUBLE_EQ(r.fcc_domain_diameter, 1.175e-3);
  const Packing p = generate_packing(r, 1);
  EXPECT_EQ(p.stats.n_tetrapods, 150u);
  EXPECT_NEAR(static_cast<double>(p.stats.n_water) / r.target_water_count, 1.0, 0.02);
  EXPECT_NEAR(100.0 * p.stats.alginate_mass_fraction, 6.54, 0.1);
  // lambda = 2 at half the diameter needs a 1v shell (20) but N1 = 19: refused.
  EXPECT_THROW(small_bead_recipe(2.0, 0.5), std::invalid_argument);
}

TEST(BeadPacking, InsertionCapRaisesAClearError) {
  // 3000 tetrapods cannot fit (their spheres alone would fill ~70% of the inner region).
  PackingRecipe r = coarse_recipe(2.0);
  r.n_tetrapods = 3000;
  r.max_insertion_attempts = 200;
  r.lattice_spacing = 3.0 * r.water_radius;
  try {
    generate_packing(r, 1);
    FAIL() << "overfull recipe accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("max_insertion_attempts"), std::string::npos) << e.what();
  }
}

TEST(BeadPacking, SurfaceShellThatCannotFitIsRefused) {
  // 5v at lambda = 1: faces too small for the tetrapods (the 4v preset already leaves a margin
  // of only 1% of D between the closest neighbours).
  PackingRecipe r = paper_recipe();
  r.geodesic_frequency = 5;
  r.lattice_spacing = 3.0 * r.water_radius;
  try {
    generate_packing(r, 1);
    FAIL() << "overlapping surface shell accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("surface shell"), std::string::npos) << e.what();
  }
}

TEST(BeadPacking, UnreachableWaterTargetIsRefused) {
  PackingRecipe r = coarse_recipe(2.0);
  r.target_water_count = 100000;
  EXPECT_THROW(calibrate_lattice_spacing(r), std::runtime_error);
}

TEST(BeadSize, ClosedForms) {
  // One sphere: both diameters are its own. Two equal spheres at +-d on x: max = 2 (d + r),
  // rms = 2 sqrt(5/3 (d^2 + 3/5 r^2)).
  const std::vector<Vec3> one{{1.0, 2.0, 3.0}};
  const std::vector<double> r1{0.5};
  BeadSize s = measure_bead_size(one, r1);
  EXPECT_NEAR(s.diameter, 1.0, 1e-15);
  EXPECT_NEAR(s.diameter_rms, 1.0, 1e-15);
  EXPECT_NEAR(norm(s.centroid - one[0]), 0.0, 1e-15);
  const std::vector<Vec3> two{{-2.0, 0.0, 0.0}, {2.0, 0.0, 0.0}};
  const std::vector<double> r2{0.5, 0.5};
  s = measure_bead_size(two, r2);
  EXPECT_NEAR(s.diameter, 5.0, 1e-15);
  EXPECT_NEAR(s.diameter_rms, 2.0 * std::sqrt(5.0 / 3.0 * (4.0 + 0.15)), 1e-14);
  EXPECT_NEAR(s.volume, 2.0 * sphere_volume(0.5), 1e-15);
  // A ball filled with many small spheres: the rms diameter is the ball's (to the lattice
  // discreteness, < 1% for 27k spheres).
  const auto sites = fcc_sites_in_ball(0.04, 1.0, {0.1, 0.2, 0.3});
  const std::vector<double> radii(sites.size(), 0.02);
  EXPECT_NEAR(measure_bead_size(sites, radii).diameter_rms, 2.0, 0.02);
  EXPECT_THROW(measure_bead_size(one, r2), std::invalid_argument);
}

}  // namespace
}  // namespace tetragel::bead
