// The hydrogel bead's protocols on a small test bead (lambda = 2, 0.6 x the paper's diameter, a
// 30 mm/s wall; not a paper preset): the outputs pass the sanity checks of issue 3, and the
// same seed gives the same realisation bit for bit.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "solver/io/hdf5.h"
#include "solver/protocol/bead_run.h"

namespace tetragel::bead_run {
namespace {

nlohmann::json small_run(const char* kind) {
  return {{"preset", "small"},
          {"lambda", 2.0},
          {"diameter_ratio", 0.6},
          {"protocol",
           {{"kind", kind},
            {"rate_mm_s", 30.0},
            {"max_strain", 0.5},
            {"target_strain", 0.3},
            {"hold_time_s", 0.004}}}};
}

// One prepared bead shared by the protocol tests (preparation is most of the cost).
class BeadProtocols : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    spec_ = new RunSpec(parse_run(small_run("monotonic"), "test"));
    packing_ = new bead::Packing(bead::generate_packing(recipe_for(*spec_), 7));
    prepared_ = new System(build_system(*packing_, *spec_));
    report_ = new PreparationReport(prepare(*prepared_, *packing_, *spec_, nullptr));
  }
  static void TearDownTestSuite() {
    delete spec_;
    delete packing_;
    delete prepared_;
    delete report_;
  }
  static ProtocolResult run_kind(const char* kind) {
    System sys = *prepared_;
    return run_protocol(sys, parse_run(small_run(kind), "test"), nullptr);
  }
  static RunSpec* spec_;
  static bead::Packing* packing_;
  static System* prepared_;
  static PreparationReport* report_;
};
RunSpec* BeadProtocols::spec_ = nullptr;
bead::Packing* BeadProtocols::packing_ = nullptr;
System* BeadProtocols::prepared_ = nullptr;
PreparationReport* BeadProtocols::report_ = nullptr;

TEST_F(BeadProtocols, PreparationHoldsTheBeadTogether) {
  // The shell compacts to 50 % solid inside it; once released, cohesion must keep the bead: its
  // outer diameter may relax but not blow up. Bound: 1.3 x the shell diameter (a bead that loses
  // spheres beyond the 5 % cohesion reach grows far more than that).
  EXPECT_GT(report_->bead_diameter, 0.0);
  EXPECT_LT(report_->bead_diameter, 1.3 * 2.0 * report_->shell_final_radius);
  EXPECT_FALSE(report_->equilibration_capped)
      << "force ratio " << report_->equilibration_force_ratio;
}

TEST_F(BeadProtocols, MonotonicForceRisesWithStrain) {
  const ProtocolResult r = run_kind("monotonic");
  ASSERT_TRUE(r.ended_early.empty()) << r.ended_early;
  ASSERT_GE(r.grid_strain.back(), 0.5 - 1e-9);
  // Sampled every 0.1 of strain the force must rise strictly (individual samples may wiggle as
  // contacts rearrange, so only a coarse monotonicity is a property of the model). Up to 0.4
  // only: this 32-tetrapod test bead can lose load by rearrangement beyond that (seed 7 measured
  // F(0.4) = 0.103 N, F(0.5) = 0.087 N); the coarse lambda = 2 bead rises to 0.6 (docs/bead.md).
  double previous = 0.0;
  for (double e = 0.1; e <= 0.4 + 1e-9; e += 0.1) {
    const auto k = static_cast<std::size_t>(std::lround(e / 0.005));
    ASSERT_LT(k, r.grid_force.size());
    EXPECT_GT(r.grid_force[k], previous) << "at strain " << e;
    previous = r.grid_force[k];
  }
  EXPECT_GT(r.initial_height, 0.0);
  // Lateral expansion under compression: the silhouette widens.
  EXPECT_GT(r.lateral_width.back(), r.initial_width);
}

TEST_F(BeadProtocols, CyclicUnloadsToZeroForce) {
  const ProtocolResult r = run_kind("cyclic");
  ASSERT_TRUE(r.ended_early.empty()) << r.ended_early;
  bool unloaded = false;
  for (std::int64_t p : r.phase) unloaded = unloaded || p == 2;
  ASSERT_TRUE(unloaded);
  EXPECT_LE(r.force.back(), 0.0);
  // Residual strain: some permanent set is allowed, never more than the strain applied.
  EXPECT_GE(r.residual_strain, 0.0);
  EXPECT_LT(r.residual_strain, 0.3);
}

TEST_F(BeadProtocols, RelaxationForceDecaysOnHold) {
  const ProtocolResult r = run_kind("relaxation");
  double at_start = -1.0, at_end = -1.0;
  for (std::size_t k = 0; k < r.phase.size(); ++k)
    if (r.phase[k] == 3) {
      if (at_start < 0.0) at_start = r.force[k];
      at_end = r.force[k];
    }
  ASSERT_GT(at_start, 0.0) << "the hold was never reached";
  EXPECT_LT(at_end, at_start);
  EXPECT_GT(at_end, 0.0) << "the bead still carries load at constant strain";
}

TEST(BeadDeterminism, SameSeedSameFileDifferentSeedDifferent) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("tetragel_det_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  nlohmann::json cfg = small_run("monotonic");
  cfg["protocol"]["max_strain"] = 0.1;
  const RunSpec spec = parse_run(cfg, "test");
  run(spec, 3, (dir / "a.h5").string(), nullptr);
  run(spec, 3, (dir / "b.h5").string(), nullptr);
  run(spec, 4, (dir / "c.h5").string(), nullptr);
  const h5::File a = h5::File::open_read((dir / "a.h5").string());
  const h5::File b = h5::File::open_read((dir / "b.h5").string());
  const h5::File c = h5::File::open_read((dir / "c.h5").string());
  for (const char* set :
       {"/series/force", "/series/top_wall_z", "/curve/force", "/snapshots/0/position"}) {
    const auto va = a.read_doubles(set);
    const auto vb = b.read_doubles(set);
    ASSERT_EQ(va.size(), vb.size()) << set;
    EXPECT_EQ(0, std::memcmp(va.data(), vb.data(), va.size() * sizeof(double))) << set;
  }
  EXPECT_NE(a.read_doubles("/series/force"), c.read_doubles("/series/force"));
  EXPECT_FALSE(fs::exists(dir / ("a.h5.tmp." + std::to_string(::getpid()))));
  fs::remove_all(dir);
}

TEST(BeadRunInput, InvalidRunNamesPointerAndRule) {
  nlohmann::json cfg = small_run("monotonic");
  cfg["protocol"]["rate_mm_s"] = -1.0;
  cfg["overrides"] = {{"cohesion", {{"s_max", 1.9}}}};
  try {
    parse_run(cfg, "RUN.json");
    FAIL() << "accepted an invalid run";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/protocol/rate_mm_s"), std::string::npos) << what;
    EXPECT_NE(what.find("exclusiveMinimum"), std::string::npos) << what;
  }
}

TEST(BeadRunInput, ADiameterRatioTooSmallForItsPackingIsAnInputError) {
  // 0.5 x at lambda = 2 has 19 tetrapods, fewer than its surface shell of 20: refused when the
  // run is read (tetragel-solver exits 2), not when the packing is generated (it exited 1).
  nlohmann::json cfg = small_run("monotonic");
  cfg["diameter_ratio"] = 0.5;
  try {
    parse_run(cfg, "RUN.json");
    FAIL() << "accepted an infeasible packing";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("RUN.json: /diameter_ratio:"), std::string::npos) << what;
    EXPECT_NE(what.find("smaller than the surface shell"), std::string::npos) << what;
    EXPECT_NE(what.find("[feasible packing recipe]"), std::string::npos) << what;
  }
  // A packing file brings its own packing: the preset's recipe is not generated then.
  cfg["packing_file"] = "PACKING.h5";
  EXPECT_NO_THROW(parse_run(cfg, "RUN.json"));
}

}  // namespace
}  // namespace tetragel::bead_run
