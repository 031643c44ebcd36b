// Name (orchestrator/diagnose/name.h) on synthetic recording sets made from a baseline curve
// with one effect hidden in them, written here in closed form independently of the surrogates:
// every candidate is named on its own sets, sets without an effect give "none", a fitted
// parameter comes back, the held-out RMSLE falls; with one bead size drainage and viscoelastic
// bonds are reported as tied; a confusion matrix over candidates x seeds; the Model mapping and
// the report fields, through Locate on the same sets.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <iostream>
#include <map>
#include <random>
#include <sstream>

#include "orchestrator/diagnose/model.h"
#include "orchestrator/diagnose/name.h"
#include "orchestrator/diagnose/report.h"

namespace tetragel::diagnose {
namespace {

constexpr std::size_t kPoints = 121;  // 0.000-0.600 by 0.005
const std::vector<double> kRates{0.1, 0.15, 0.3, 0.5, 1.0, 3.0};
constexpr double kDiameterRef = 2.2;  // mm

double strain(std::size_t i) { return 0.005 * static_cast<double>(i); }

// The baseline: a Hertz onset times an exponential stiffening, ~0.27 N at eps = 0.3.
double baseline(double eps) {
  return eps > 0.0 ? 0.5 * std::pow(eps, 1.5) * std::exp(4.0 * eps) : 0.0;
}

struct Batch {
  std::string name;
  double diameter_mm = kDiameterRef, age_days = 30.0;
};

struct Design {
  std::vector<Batch> batches;
  std::size_t replicates_per_batch = 3;
  double bead_cv = 0.08;      // per-bead stiffness factor (the replicate scatter)
  double point_cv = 0.01;     // noise along one curve
  double diameter_cv = 0.04;  // within a batch
  std::size_t n_sim = 10;
  double sim_cv = 0.08;
  bool batch_labels = true;
};

// Three batches of different diameters and ages (ages not in the order of the diameters, so
// that aging and size are not the same pattern).
Design three_batches() { return {{{"A", 1.6, 150.0}, {"B", 2.2, 320.0}, {"C", 2.9, 20.0}}, 3}; }
// One bead size, one age, no batch labels: 9 replicates per rate.
Design one_size() {
  Design d{{{"", kDiameterRef, 30.0}}, 9};
  d.batch_labels = false;
  return d;
}

struct Hidden {
  Mechanism mechanism = Mechanism::kNone;
  double a = 0.0, b = 0.0;  // the effect's parameters (see truth_force)
};

// The recording's true force at recorded strain eps: the baseline with the hidden effect, in
// closed form (not through predict_log_force).
double truth_force(const Hidden& h, double eps, double rate, double d, double age,
                   double mean_age) {
  switch (h.mechanism) {
    case Mechanism::kNone:
      return baseline(eps);
    case Mechanism::kDrainage:
    case Mechanism::kViscoelastic: {
      // a = A, b = t_d at 2.2 mm (drainage, ~d^2) or tau.
      const double t =
          h.mechanism == Mechanism::kDrainage ? h.b * (d / kDiameterRef) * (d / kDiameterRef) : h.b;
      const double x = t / (eps * d / rate);
      const double m = h.a >= 0 ? 1.0 + h.a * x / (1.0 + x) : 1.0 + h.a / (1.0 + x);
      return baseline(eps) * m;
    }
    case Mechanism::kCompliance: {
      // a = k_c [N/m]: solve e + F(e) / (k_c d) = eps for the bead's own strain e by bisection.
      double lo = 0.0, hi = eps;
      for (int k = 0; k < 100; ++k) {
        const double mid = 0.5 * (lo + hi);
        (mid + baseline(mid) / (h.a * d * 1e-3) < eps ? lo : hi) = mid;
      }
      return baseline(0.5 * (lo + hi));
    }
    case Mechanism::kPreCompression:
      return baseline(eps + h.a);  // a = eps0
    case Mechanism::kAging:
      return baseline(eps) * std::exp(h.a * (age - mean_age));  // a = beta [1/day]
    case Mechanism::kSizeScatter:
      return baseline(eps) * std::pow(d / kDiameterRef, h.a);  // a = exponent
  }
  return baseline(eps);
}

std::vector<NameGroup> make_set(const Hidden& h, const Design& design, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  double mean_age = 0.0;
  for (const Batch& b : design.batches) mean_age += b.age_days;
  mean_age /= static_cast<double>(design.batches.size());
  std::vector<NameGroup> out;
  for (const double rate : kRates) {
    NameGroup g;
    g.param_set_id = "p";
    g.protocol = "monotonic";
    g.rate_mm_s = rate;
    // The simulated ensemble's mean is off the baseline by its own standard error.
    const double sim_error =
        std::exp(design.sim_cv / std::sqrt(static_cast<double>(design.n_sim)) * normal(rng));
    for (std::size_t i = 0; i < kPoints; ++i) {
      g.simulated.push_back(
          PointStats{design.n_sim, baseline(strain(i)) * sim_error, design.sim_cv});
    }
    for (const Batch& b : design.batches) {
      for (std::size_t k = 0; k < design.replicates_per_batch; ++k) {
        ReplicateCurve r;
        r.diameter_mm = b.diameter_mm * (1.0 + design.diameter_cv * normal(rng));
        r.age_days = b.age_days;
        if (design.batch_labels) r.batch = b.name;
        const double bead = std::exp(design.bead_cv * normal(rng));
        for (std::size_t i = 0; i < kPoints; ++i) {
          const double f = truth_force(h, strain(i), rate, r.diameter_mm, b.age_days, mean_age);
          r.force_n.push_back(i == 0 ? std::optional<double>(0.0)
                                     : f * bead * (1.0 + design.point_cv * normal(rng)));
        }
        g.replicates.push_back(std::move(r));
      }
    }
    out.push_back(std::move(g));
  }
  return out;
}

// Moderate amplitudes, one per seed index (the sign of A alternates).
Hidden hidden(Mechanism m, std::size_t k) {
  switch (m) {
    case Mechanism::kNone:
      return {m, 0.0, 0.0};
    case Mechanism::kDrainage:
      return {m, std::vector<double>{-0.3, 0.35, -0.25}[k % 3],
              std::vector<double>{1.0, 0.5, 2.0}[k % 3]};
    case Mechanism::kViscoelastic:
      return {m, std::vector<double>{-0.3, 0.3, -0.25}[k % 3],
              std::vector<double>{0.5, 1.0, 2.0}[k % 3]};
    case Mechanism::kCompliance:
      return {m, std::vector<double>{3e4, 2e4, 5e4}[k % 3], 0.0};
    case Mechanism::kPreCompression:
      return {m, std::vector<double>{0.01, -0.008, 0.012}[k % 3], 0.0};
    case Mechanism::kAging:
      return {m, std::vector<double>{0.0015, -0.0012, 0.002}[k % 3], 0.0};
    case Mechanism::kSizeScatter:
      return {m, 2.0, 0.0};
  }
  return {m, 0.0, 0.0};
}

std::string evidence_table(const NameResult& r) {
  std::ostringstream out;
  for (const Evidence& e : r.evidence) {
    out << to_string(e.mechanism) << ": ";
    if (!e.applicable) {
      out << "n/a (" << e.not_applicable << ")\n";
      continue;
    }
    for (const FittedParameter& p : e.parameters) out << p.name << "=" << p.value << " ";
    out << "train " << e.training_score << " held " << e.heldout_score << " pen " << e.penalty
        << " delta " << e.delta << " w " << e.weight << "\n";
  }
  return out.str();
}

const FittedParameter& parameter(const NameResult& r, Mechanism m, const std::string& name) {
  for (const FittedParameter& p : r.of(m).parameters) {
    if (p.name == name) return p;
  }
  throw std::out_of_range(name);
}

TEST(DiagnoseName, RegistryHasEveryCandidateWithUnitsAndPriors) {
  const std::vector<std::string> names{
      "none", "drainage", "viscoelastic", "compliance", "pre_compression", "aging", "size_scatter"};
  ASSERT_EQ(candidates().size(), names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    const Candidate& c = candidates()[i];
    EXPECT_EQ(to_string(c.mechanism), names[i]);
    EXPECT_FALSE(c.physics.empty());
    for (const ParameterSpec& p : c.parameters) {
      EXPECT_FALSE(p.unit.empty()) << p.name;
      EXPECT_LT(p.lo, p.hi) << p.name;
      for (const double s : p.starts) {
        EXPECT_GE(s, p.lo) << p.name;
        EXPECT_LE(s, p.hi) << p.name;
      }
    }
  }
  EXPECT_TRUE(candidates()[0].parameters.empty());
}

// The surrogates against the closed forms the sets are made with (the same physics, written
// twice).
TEST(DiagnoseName, SurrogatesReproduceTheClosedForms) {
  std::vector<std::optional<double>> log_base(kPoints);
  for (std::size_t i = 1; i < kPoints; ++i) log_base[i] = std::log(baseline(strain(i)));
  const stats::StrainGrid grid;
  const SetReference ref{kDiameterRef, 100.0};
  const ReplicateContext ctx{0.3, 2.9, 250.0};
  struct Case {
    Hidden h;
    std::vector<double> theta;
  };
  const std::vector<Case> cases{
      {{Mechanism::kDrainage, -0.3, 1.0}, {-0.3, 1.0}},
      {{Mechanism::kDrainage, 0.4, 0.2}, {0.4, 0.2}},
      {{Mechanism::kViscoelastic, -0.2, 0.7}, {-0.2, 0.7}},
      {{Mechanism::kCompliance, 2e4, 0.0}, {2e4}},
      {{Mechanism::kPreCompression, 0.01, 0.0}, {0.01}},
      {{Mechanism::kAging, 0.002, 0.0}, {0.002}},
      {{Mechanism::kSizeScatter, 2.0, 0.0}, {2.0}},
  };
  for (const Case& c : cases) {
    const auto p = predict_log_force(c.h.mechanism, c.theta, log_base, grid, ctx, ref);
    for (std::size_t i = 4; i < kPoints - 4; ++i) {
      ASSERT_TRUE(p[i]) << to_string(c.h.mechanism) << " " << i;
      const double want = std::log(truth_force(c.h, strain(i), 0.3, 2.9, 250.0, 100.0));
      // Compliance and the strain shift interpolate ln F between grid points.
      const double tol =
          c.h.mechanism == Mechanism::kCompliance || c.h.mechanism == Mechanism::kPreCompression
              ? 2e-3
              : 1e-12;
      EXPECT_NEAR(*p[i], want, tol) << to_string(c.h.mechanism) << " eps " << strain(i);
    }
  }
}

NameResult name_set(Mechanism m, std::size_t k, const Design& design, NameOptions o = {}) {
  return name_mechanism(make_set(hidden(m, k), design, 1000 + 17 * k + 101 * static_cast<int>(m)),
                        o);
}

TEST(DiagnoseName, EveryCandidateIsNamedOnItsOwnSet) {
  for (const Candidate& c : candidates()) {
    const NameResult r = name_set(c.mechanism, 0, three_batches());
    ASSERT_TRUE(r.possible) << r.reason;
    EXPECT_EQ(r.mechanism, c.mechanism) << to_string(c.mechanism) << "\n" << evidence_table(r);
    EXPECT_TRUE(r.tied.empty()) << to_string(c.mechanism) << "\n" << evidence_table(r);
    EXPECT_GT(r.confidence, 0.5) << to_string(c.mechanism) << "\n" << evidence_table(r);
  }
}

TEST(DiagnoseName, NoEffectGivesNoneAndTheHeldOutScoreIsAboutOne) {
  for (std::size_t k = 0; k < 3; ++k) {
    for (const Design& d : {three_batches(), one_size()}) {
      const NameResult r = name_set(Mechanism::kNone, k, d);
      ASSERT_TRUE(r.possible);
      EXPECT_EQ(r.mechanism, Mechanism::kNone) << evidence_table(r);
      // Under the truth each observation's z^2 has mean one.
      EXPECT_GT(r.of(Mechanism::kNone).heldout_score, 0.3) << evidence_table(r);
      EXPECT_LT(r.of(Mechanism::kNone).heldout_score, 2.5) << evidence_table(r);
      // The model is exact, so its held-out RMSLE is the scatter's floor, as its z^2 is one.
      double rmsle2 = 0.0, floor2 = 0.0;
      for (const RmsleRow& row : r.rmsle) {
        ASSERT_TRUE(row.before_relative && row.floor_relative);
        rmsle2 += *row.before_relative * *row.before_relative;
        floor2 += *row.floor_relative * *row.floor_relative;
      }
      EXPECT_GT(std::sqrt(rmsle2 / floor2), std::sqrt(0.3)) << evidence_table(r);
      EXPECT_LT(std::sqrt(rmsle2 / floor2), std::sqrt(2.5)) << evidence_table(r);
    }
  }
}

TEST(DiagnoseName, FittedParametersComeBack) {
  // Drainage: t_d at 2.2 mm = 1 s, A = -0.3 (seed index 0).
  NameResult r = name_set(Mechanism::kDrainage, 0, three_batches());
  ASSERT_EQ(r.mechanism, Mechanism::kDrainage) << evidence_table(r);
  // The set's reference diameter is the geometric mean of the replicates' (~2.17 mm), so the
  // fitted t_d_ref is the truth scaled by (d_ref / 2.2)^2.
  const double scale = std::pow(r.reference.diameter_mm / kDiameterRef, 2.0);
  EXPECT_NEAR(std::log(parameter(r, Mechanism::kDrainage, "t_d_ref").value / scale), 0.0,
              std::log(1.5))
      << evidence_table(r);
  EXPECT_NEAR(parameter(r, Mechanism::kDrainage, "A").value, -0.3, 0.08) << evidence_table(r);
  // Compliance: k_c = 3e4 N/m within 30 %.
  r = name_set(Mechanism::kCompliance, 0, three_batches());
  ASSERT_EQ(r.mechanism, Mechanism::kCompliance) << evidence_table(r);
  EXPECT_NEAR(std::log(parameter(r, Mechanism::kCompliance, "k_c").value / 3e4), 0.0, std::log(1.3))
      << evidence_table(r);
  // Strain origin: eps0 = 0.01 within 0.002; size exponent 2 within 0.5.
  r = name_set(Mechanism::kPreCompression, 0, three_batches());
  EXPECT_NEAR(parameter(r, Mechanism::kPreCompression, "eps0").value, 0.01, 0.002)
      << evidence_table(r);
  r = name_set(Mechanism::kSizeScatter, 0, three_batches());
  EXPECT_NEAR(parameter(r, Mechanism::kSizeScatter, "p").value, 2.0, 0.5) << evidence_table(r);
}

TEST(DiagnoseName, HeldOutRmsleFallsForTheNamedMechanism) {
  for (const Mechanism m : {Mechanism::kDrainage, Mechanism::kCompliance,
                            Mechanism::kPreCompression, Mechanism::kAging}) {
    const NameResult r = name_set(m, 0, three_batches());
    ASSERT_EQ(r.mechanism, m) << evidence_table(r);
    // One row per held-out cell: six rates x three batches.
    ASSERT_EQ(r.rmsle.size(), 3 * kRates.size());
    double before = 0.0, after = 0.0;
    for (const RmsleRow& row : r.rmsle) {
      ASSERT_TRUE(row.before_relative && row.after_relative && row.before_log1p && row.after_log1p);
      before += *row.before_relative;
      after += *row.after_relative;
      EXPECT_GT(row.points, 70u);  // 0.10-0.50 by 0.005: 81 points
    }
    EXPECT_LT(after, 0.7 * before) << to_string(m) << " before " << before << " after " << after;
    // What the fit leaves is within 1.6 x the scatter's floor. (The floor counts the model's
    // finite mean, which these designs' exact simulated curves do not have: the concealed
    // effects here are below it before the fit too.)
    double floor = 0.0;
    for (const RmsleRow& row : r.rmsle) floor += *row.floor_relative;
    EXPECT_LT(after, 1.6 * floor) << to_string(m) << " after " << after << " floor " << floor;
  }
}

TEST(DiagnoseName, OneBeadSizeTiesDrainageWithViscoelasticBonds) {
  for (const Mechanism m : {Mechanism::kDrainage, Mechanism::kViscoelastic}) {
    const NameResult r = name_set(m, 0, one_size());
    ASSERT_TRUE(r.possible);
    const bool named_pair =
        (r.mechanism == Mechanism::kDrainage || r.mechanism == Mechanism::kViscoelastic) &&
        r.tied.size() == 1 &&
        (r.tied[0] == Mechanism::kDrainage || r.tied[0] == Mechanism::kViscoelastic) &&
        r.tied[0] != r.mechanism;
    EXPECT_TRUE(named_pair) << to_string(m) << "\n" << evidence_table(r);
    // The weight is split between the two, not given to one.
    EXPECT_GT(r.of(Mechanism::kDrainage).weight, 0.15) << evidence_table(r);
    EXPECT_GT(r.of(Mechanism::kViscoelastic).weight, 0.15) << evidence_table(r);
    EXPECT_GT(r.confidence, 0.8) << evidence_table(r);
    ASSERT_FALSE(r.notes.empty());
    EXPECT_NE(r.notes.front().find("one bead size"), std::string::npos);
  }
}

// One group per rate and batch (as with one model campaign per bead size), each with the
// recordings' hold times: t50 = 2 s (d / 2.2 mm)^2 (drainage) or 2 s at every size (any other
// truth), 10 % scatter; n_sim = 0, so no hold-ratio test, only the hold-time size test.
std::vector<NameGroup> with_hold_times(const std::vector<NameGroup>& pooled, Mechanism truth) {
  std::vector<NameGroup> groups;
  for (const NameGroup& g : pooled) {
    std::map<std::string, NameGroup> by_batch;
    for (const ReplicateCurve& r : g.replicates) {
      auto [it, fresh] = by_batch.try_emplace(r.batch, g);
      if (fresh) it->second.replicates.clear();
      it->second.replicates.push_back(r);
    }
    for (auto& [batch, b] : by_batch) groups.push_back(std::move(b));
  }
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 0.1);
  for (NameGroup& g : groups) {
    double log_d = 0.0;
    for (const ReplicateCurve& r : g.replicates) log_d += std::log(r.diameter_mm);
    const double d = std::exp(log_d / static_cast<double>(g.replicates.size()));
    const double t50 =
        2.0 * (truth == Mechanism::kDrainage ? (d / kDiameterRef) * (d / kDiameterRef) : 1.0);
    HoldEvidence h;
    h.n_rec_t50 = 3;
    h.rec_log_t50_mean = std::log(t50) + normal(rng) / std::sqrt(3.0);
    h.rec_log_t50_var = 0.01;
    g.hold = h;
  }
  return groups;
}

TEST(DiagnoseName, HoldTimesGrowingAsTheSquareOfTheDiameterTellDrainageFromMaxwellBonds) {
  // A relaxation slower than every loading (1000 s at 2.2 mm): drainage and viscoelastic bonds
  // both give the same uniform stiffening 1 + A at every rate and size, so the loading curves
  // tie them (by the scores: three batch sizes, no one-size rule). With the hold times the
  // right one is named alone.
  for (const Mechanism truth : {Mechanism::kDrainage, Mechanism::kViscoelastic}) {
    const std::vector<NameGroup> groups =
        with_hold_times(make_set({truth, 0.3, 1000.0}, three_batches(), 99), truth);
    std::vector<NameGroup> loading_only = groups;
    for (NameGroup& g : loading_only) g.hold.reset();
    const NameResult tied = name_mechanism(loading_only);
    ASSERT_TRUE(tied.mechanism == Mechanism::kDrainage ||
                tied.mechanism == Mechanism::kViscoelastic)
        << evidence_table(tied);
    EXPECT_EQ(tied.tied.size(), 1u) << evidence_table(tied);
    const NameResult r = name_mechanism(groups);
    EXPECT_EQ(r.mechanism, truth) << to_string(truth) << "\n" << evidence_table(r);
    EXPECT_TRUE(r.tied.empty()) << to_string(truth) << "\n" << evidence_table(r);
    ASSERT_FALSE(r.notes.empty());
    EXPECT_NE(r.notes.back().find("hold-time size test"), std::string::npos) << r.notes.back();
  }
}

// Loading curves of three sizes (x 1.8) alone lead the right one of the two by less than the
// margin: tied, the lead in the weights; the hold times name it alone (above).
TEST(DiagnoseName, TheLoadingOfThreeSizesAloneTiesDrainageWithMaxwellBonds) {
  const NameResult r =
      name_mechanism(make_set(hidden(Mechanism::kDrainage, 0), three_batches(), 1000));
  EXPECT_EQ(r.mechanism, Mechanism::kDrainage) << evidence_table(r);
  EXPECT_EQ(r.tied, std::vector<Mechanism>{Mechanism::kViscoelastic}) << evidence_table(r);
  EXPECT_GT(r.of(Mechanism::kDrainage).delta, r.of(Mechanism::kViscoelastic).delta + 2.0)
      << evidence_table(r);
}

TEST(DiagnoseName, NamingNeedsSomethingToHoldOut) {
  std::vector<NameGroup> one_rate = make_set(hidden(Mechanism::kDrainage, 0), one_size(), 5);
  one_rate.resize(1);
  const NameResult r = name_mechanism(one_rate);
  EXPECT_FALSE(r.possible);
  EXPECT_NE(r.reason.find("two or more rates"), std::string::npos) << r.reason;
  NameOptions o;
  o.holdout = Holdout::kProtocol;
  EXPECT_FALSE(name_mechanism(make_set(hidden(Mechanism::kNone, 0), one_size(), 5), o).possible);
  o.holdout = Holdout::kNone;
  const NameResult in_sample = name_mechanism(one_rate, o);
  EXPECT_TRUE(in_sample.possible);
  EXPECT_EQ(in_sample.rmsle.size(), 1u);
}

TEST(DiagnoseName, AgingAndSizeNeedTheirMetadata) {
  Design d = one_size();
  d.diameter_cv = 0.0;
  d.n_sim = 1;
  const NameResult r = name_set(Mechanism::kNone, 1, d);
  EXPECT_FALSE(r.of(Mechanism::kAging).applicable);
  EXPECT_FALSE(r.of(Mechanism::kSizeScatter).applicable);
  EXPECT_TRUE(r.of(Mechanism::kDrainage).applicable);
  EXPECT_EQ(r.mechanism, Mechanism::kNone) << evidence_table(r);
}

// Size scatter inside one batch, as the proof's sets have it (docs/diagnosis-proof.md): one
// nominal size, diameters scattered by 15 % per replicate, a bead-to-bead scatter of 35 % in the
// recordings and the simulation alike. The variance test alone misses it (2 of these 3 seeds
// named none when the trend test was switched off): the size adds 30 % to a 35 % scatter. The
// diameter-trend test (each replicate's residual against ln d) sees F ~ d^2, and finds nothing
// when the same diameters carry no effect.
TEST(DiagnoseName, SizeScatterWithinOneBatchIsNamedFromTheDiameterTrend) {
  Design d = one_size();
  d.replicates_per_batch = 8;
  d.diameter_cv = 0.15;
  d.bead_cv = 0.35;
  d.sim_cv = 0.35;
  d.n_sim = 24;
  for (std::size_t k = 0; k < 3; ++k) {
    const NameResult size = name_set(Mechanism::kSizeScatter, k, d);
    ASSERT_TRUE(size.possible) << size.reason;
    // Every cell adds its residual, its scatter test and its diameter trend.
    EXPECT_EQ(size.observations, 3 * size.cells);
    EXPECT_EQ(size.mechanism, Mechanism::kSizeScatter) << evidence_table(size);
    EXPECT_NEAR(parameter(size, Mechanism::kSizeScatter, "p").value, 2.0, 0.7)
        << evidence_table(size);
    const NameResult none = name_set(Mechanism::kNone, k, d);
    EXPECT_EQ(none.mechanism, Mechanism::kNone) << evidence_table(none);
    EXPECT_LT(none.of(Mechanism::kSizeScatter).delta, 0.0) << evidence_table(none);
  }
  // Diameters within 3 % (sd of ln d): no trend test, two observations per cell.
  d.diameter_cv = 0.01;
  const NameResult narrow = name_set(Mechanism::kNone, 0, d);
  EXPECT_EQ(narrow.observations, 2 * narrow.cells);
}

// The set's rate groups again as relaxation tests (the same loading curves) with a hold of
// `duration` s at eps = 0.3: the model's ln F(t_c)/F(t0) = -0.02 (sd 0.01 over 10 beads), the
// recordings' that plus `recorded_shift` (sd 0.01 over their replicates).
std::vector<NameGroup> with_holds(std::vector<NameGroup> set, double duration,
                                  const std::function<double(double rate)>& recorded_shift) {
  const std::size_t n = set.size();
  for (std::size_t k = 0; k < n; ++k) {
    NameGroup g = set[k];
    g.protocol = "relaxation";
    HoldEvidence h;
    h.duration_s = duration;
    h.strain = 0.3;
    h.sim_mean = -0.02;
    h.sim_var = 1e-4;
    h.n_sim = 10;
    h.rec_mean = -0.02 + recorded_shift(g.rate_mm_s);
    h.rec_var = 1e-4;
    h.n_rec = g.replicates.size();
    g.hold = h;
    set.push_back(std::move(g));
  }
  return set;
}

// The hold of a standard linear solid read as the surrogates read a rate factor (written out
// here, not through predict_hold_log_shift): loaded to eps = 0.3 of a d = 2.2 mm bead at the
// rate, the factor 1 + A / (1 + t_L / tau) relaxes towards 1 as exp(-t / tau).
double sls_hold_shift(double a, double tau, double rate, double duration) {
  const double t_load = 0.3 * kDiameterRef / rate;
  const double loaded = 1.0 + a / (1.0 + t_load / tau);
  return std::log((1.0 + (loaded - 1.0) * std::exp(-duration / tau)) / loaded);
}

// The hold relaxation beyond the loading's stiffening, B, against its closed form: with A = 0 a
// bead loaded over t_L and held for t relaxes ln(1 - B u (1 - exp(-t / tau))), u = 1 / (1 +
// t_L / tau) the share a loading of t_L leaves unrelaxed (the rate factor's own law); the same
// tau for viscoelastic bonds at any size, t_d ~ d^2 for drainage; with A > 0 it adds to the
// standard linear solid's shift. A faster loading leaves more of B to relax on the hold.
TEST(DiagnoseName, TheHoldRelaxationBeyondTheStiffeningHasItsClosedForm) {
  const SetReference ref{kDiameterRef, std::nullopt};
  const ReplicateContext at_ref{0.3, kDiameterRef, std::nullopt};
  const ReplicateContext larger{0.3, 2.0 * kDiameterRef, std::nullopt};
  const ReplicateContext faster{3.0, kDiameterRef, std::nullopt};
  const auto shift = [&](Mechanism m, std::vector<double> theta, const ReplicateContext& c,
                         double t) { return predict_hold_log_shift(m, theta, 0.3, t, c, ref); };
  // B u (1 - exp(-t / tau)) for a bead of d loaded at v to 30 % strain.
  const auto beyond = [](double d, double v, double tau, double t) {
    const double t_load = 0.3 * d / v;
    return std::log(1.0 - 0.4 / (1.0 + t_load / tau) * (1.0 - std::exp(-t / tau)));
  };
  for (const double t : {0.1, 1.0, 10.0}) {
    const double expected = beyond(kDiameterRef, 0.3, 1.0, t);
    EXPECT_NEAR(shift(Mechanism::kViscoelastic, {0.0, 1.0, 0.4}, at_ref, t), expected, 1e-12);
    EXPECT_NEAR(shift(Mechanism::kViscoelastic, {0.0, 1.0, 0.4}, larger, t),
                beyond(2.0 * kDiameterRef, 0.3, 1.0, t), 1e-12);
    EXPECT_NEAR(shift(Mechanism::kDrainage, {0.0, 1.0, 0.4}, at_ref, t), expected, 1e-12);
    EXPECT_NEAR(shift(Mechanism::kDrainage, {0.0, 1.0, 0.4}, larger, t),
                beyond(2.0 * kDiameterRef, 0.3, 4.0, t), 1e-12);
    EXPECT_NEAR(shift(Mechanism::kViscoelastic, {0.0, 1.0, 0.4}, faster, t),
                beyond(kDiameterRef, 3.0, 1.0, t), 1e-12);
    EXPECT_LT(shift(Mechanism::kViscoelastic, {0.0, 1.0, 0.4}, faster, t), expected);
    EXPECT_NEAR(shift(Mechanism::kViscoelastic, {0.3, 1.0, 0.4}, at_ref, t),
                sls_hold_shift(0.3, 1.0, 0.3, t) + expected, 1e-12);
    // Without B (a set without holds) the shift is the standard linear solid's alone.
    EXPECT_NEAR(shift(Mechanism::kViscoelastic, {0.3, 1.0}, at_ref, t),
                sls_hold_shift(0.3, 1.0, 0.3, t), 1e-12);
  }
  EXPECT_EQ(shift(Mechanism::kAging, {0.01}, at_ref, 1.0), 0.0);
}

TEST(DiagnoseName, HoldsAreScoredAgainstEachCandidatesRelaxation) {
  const Design d = one_size();
  // No effect, holds like the model's: none, one more observation per relaxation group.
  const auto plain = make_set(hidden(Mechanism::kNone, 0), d, 77);
  const auto held = with_holds(plain, 10.0, [](double) { return 0.0; });
  auto stripped = held;
  for (NameGroup& g : stripped) g.hold.reset();
  const NameResult none = name_mechanism(held);
  EXPECT_EQ(none.mechanism, Mechanism::kNone) << evidence_table(none);
  EXPECT_EQ(none.observations, name_mechanism(stripped).observations + kRates.size())
      << evidence_table(none);
  ASSERT_FALSE(none.notes.empty());
  EXPECT_NE(none.notes.back().find("hold(s) scored"), std::string::npos) << none.notes.back();
  // Stiffening with rate (A = 0.3, tau = 1 s) whose holds relax as the same relaxation predicts:
  // the relaxation candidates gain on none, more than from the loading curves alone.
  const Hidden visco{Mechanism::kViscoelastic, 0.3, 1.0};
  const auto stiff = with_holds(make_set(visco, d, 78), 2.0,
                                [](double rate) { return sls_hold_shift(0.3, 1.0, rate, 2.0); });
  auto stiff_stripped = stiff;
  for (NameGroup& g : stiff_stripped) g.hold.reset();
  const NameResult loading_only = name_mechanism(stiff_stripped);
  const NameResult with = name_mechanism(stiff);
  EXPECT_TRUE(with.mechanism == Mechanism::kViscoelastic || with.mechanism == Mechanism::kDrainage)
      << evidence_table(with);
  EXPECT_GT(with.of(Mechanism::kViscoelastic).delta,
            loading_only.of(Mechanism::kViscoelastic).delta + 10.0)
      << evidence_table(loading_only) << evidence_table(with);
  // Without holds the relaxation candidates have no hold relaxation B to fit.
  EXPECT_EQ(loading_only.of(Mechanism::kViscoelastic).parameters.size(), 2u)
      << evidence_table(loading_only);
  ASSERT_EQ(with.of(Mechanism::kViscoelastic).parameters.size(), 3u) << evidence_table(with);
  // Holds consistent with the loading's stiffening need no relaxation beyond it.
  EXPECT_LT(with.of(Mechanism::kViscoelastic).parameters[2].value, 0.1) << evidence_table(with);
  // Holds that relax more than the model's while the loading curves match it at every rate (the
  // proof's beads with Maxwell elements off the load path, docs/diagnosis-proof.md): B = 0.6 with
  // tau = 1 s, of which a loading of t_L leaves 1 / (1 + t_L / tau) to relax on the 10 s hold
  // (8-49 % over the rates here).
  const auto off_path = [](double rate) {
    const double t_load = 0.3 * kDiameterRef / rate;
    return std::log(1.0 - 0.6 / (1.0 + t_load) * (1.0 - std::exp(-10.0)));
  };
  const NameResult relaxing = name_mechanism(with_holds(plain, 10.0, off_path));
  // Every hold but the slowest is off by its cap (z = 8, z^2 = 64) under none.
  EXPECT_GT(relaxing.of(Mechanism::kNone).heldout_chi2 - none.of(Mechanism::kNone).heldout_chi2,
            5 * 50.0)
      << evidence_table(relaxing);
  // The relaxation on hold beyond the loading's stiffening (B) explains them with a loading that
  // hardly stiffens: on one bead size the two relaxation candidates, tied, each with a small A
  // and the holds' relaxation at every rate.
  const auto check_relaxation = [&](const NameResult& r, const std::function<double(double)>& log_r,
                                    bool small_amplitude) {
    EXPECT_TRUE(r.mechanism == Mechanism::kViscoelastic || r.mechanism == Mechanism::kDrainage)
        << evidence_table(r);
    EXPECT_EQ(r.tied.size(), 1u) << evidence_table(r);
    for (const Mechanism m : {Mechanism::kViscoelastic, Mechanism::kDrainage}) {
      const Evidence& e = r.of(m);
      ASSERT_EQ(e.parameters.size(), 3u) << evidence_table(r);
      EXPECT_GT(e.parameters[2].value, 0.25) << evidence_table(r);
      if (small_amplitude) {
        EXPECT_LT(std::abs(e.parameters[0].value), 0.15) << evidence_table(r);
      }
      std::vector<double> theta;
      for (const FittedParameter& p : e.parameters) theta.push_back(p.value);
      for (const double rate : kRates) {
        const ReplicateContext c{rate, r.reference.diameter_mm, std::nullopt};
        EXPECT_NEAR(predict_hold_log_shift(m, theta, 0.3, 10.0, c, r.reference), log_r(rate), 0.05)
            << to_string(m) << " at " << rate << " mm/s\n"
            << evidence_table(r);
      }
    }
  };
  check_relaxation(relaxing, off_path, true);
  // A relaxation by 30 % at every rate is no single relaxation time's: the loading of the slow
  // rates leaves too little unrelaxed. The relaxation candidates still explain it (a long time,
  // the model read as the fast limit: A < 0), where none and the instrument effects cannot.
  check_relaxation(
      name_mechanism(with_holds(plain, 10.0, [](double) { return std::log(0.7); })),
      [](double) { return std::log(0.7); }, false);
  EXPECT_LT(none.of(Mechanism::kNone).heldout_score, 2.5) << evidence_table(none);
  std::cout << "viscoelastic delta: loading only "
            << loading_only.of(Mechanism::kViscoelastic).delta << ", with holds "
            << with.of(Mechanism::kViscoelastic).delta << "; none held-out score: matching holds "
            << none.of(Mechanism::kNone).heldout_score << ", relaxing holds "
            << relaxing.of(Mechanism::kNone).heldout_score << "\n";
}

// The Maxwell arm's dissipation over a triangular cycle against a numerical integration of the
// arm (ds/dt = k v - s / tau, k = 1, strain rate +-1 over t_L = y tau each way): the loop's
// energy over the elastic work k eps_max^2 / 2 of a spring as stiff as the arm.
TEST(DiagnoseName, TheMaxwellArmsCycleLossHasItsClosedForm) {
  for (const double y : {1e-4, 0.1, 0.5, 1.0, 3.0, 10.0, 100.0}) {
    const double tau = 1.0, t_load = y * tau;
    const std::size_t steps = 200000;
    const double dt = 2.0 * t_load / static_cast<double>(steps);
    double s = 0.0, work = 0.0;
    for (std::size_t i = 0; i < steps; ++i) {
      // The strain rate over the whole step (loading for the first half of the steps), RK4 on
      // the arm and the work s d(eps) by Simpson's rule over the step.
      const double v = 2 * i < steps ? 1.0 : -1.0;
      const auto ds = [&](double x) { return v - x / tau; };
      const double k1 = ds(s), k2 = ds(s + dt / 2 * k1), k3 = ds(s + dt / 2 * k2),
                   k4 = ds(s + dt * k3);
      const double next = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      work += dt / 6 * (s + 4 * (s + dt / 2 * k2) + next) * v;
      s = next;
    }
    const double elastic = 0.5 * t_load * t_load;
    EXPECT_NEAR(maxwell_cycle_loss(y), work / elastic, 1e-5 * std::max(1.0, work / elastic))
        << "y = " << y;
  }
  // The limits: elastic when too fast (4 y / 3), relaxed throughout when slow (4 / y).
  EXPECT_NEAR(maxwell_cycle_loss(1e-6) / 1e-6, 4.0 / 3.0, 1e-5);
  EXPECT_NEAR(maxwell_cycle_loss(1e4) * 1e4, 4.0, 1e-3);
  // The shifts: a rate candidate adds |A| loss(t_L / tau) of the model's loading work to its
  // hysteresis; aging scales it by exp(beta (age - ref)); size scatter by (d / d_ref)^(p + 1);
  // compliance and pre-compression leave it.
  const SetReference ref{kDiameterRef, 100.0};
  CycleEvidence c;
  c.strain = 0.3;
  c.sim_loading_work_mj = 0.1;
  c.sim_hysteresis_mj = 0.02;
  const std::vector<ReplicateContext> at_ref{{0.3, kDiameterRef, 160.0}};
  const double y = 0.3 * kDiameterRef / 0.3 / 2.0;
  EXPECT_NEAR(predict_cycle_log_shift(Mechanism::kViscoelastic, {-0.4, 2.0}, c, 0.3, at_ref, ref),
              std::log1p(0.4 * maxwell_cycle_loss(y) * 0.1 / 0.02), 1e-12);
  // Drainage's time grows as d^2: a bead twice the reference size relaxes 4 x more slowly.
  const std::vector<ReplicateContext> larger{{0.3, 2.0 * kDiameterRef, 160.0}};
  EXPECT_NEAR(predict_cycle_log_shift(Mechanism::kDrainage, {0.4, 2.0}, c, 0.3, larger, ref),
              std::log1p(0.4 * maxwell_cycle_loss(2.0 * y / 4.0) * 0.1 / 0.02), 1e-12);
  EXPECT_NEAR(predict_cycle_log_shift(Mechanism::kAging, {0.002}, c, 0.3, at_ref, ref),
              0.002 * 60.0, 1e-12);
  EXPECT_NEAR(predict_cycle_log_shift(Mechanism::kSizeScatter, {2.0}, c, 0.3, larger, ref),
              3.0 * std::log(2.0), 1e-12);
  EXPECT_EQ(predict_cycle_log_shift(Mechanism::kCompliance, {1e4}, c, 0.3, at_ref, ref), 0.0);
  EXPECT_EQ(predict_cycle_log_shift(Mechanism::kPreCompression, {0.01}, c, 0.3, at_ref, ref), 0.0);
}

// Cyclic groups beside the monotonic ones, with the model's loop (W_hyst 0.02 mJ of a 0.1 mJ
// loading) and the recordings' at ln W_hyst + `recorded_shift(rate)`.
std::vector<NameGroup> with_cycles(std::vector<NameGroup> set,
                                   const std::function<double(double rate)>& recorded_shift) {
  const std::size_t n = set.size();
  for (std::size_t k = 0; k < n; ++k) {
    NameGroup g = set[k];
    g.protocol = "cyclic";
    CycleEvidence c;
    c.strain = 0.3;
    c.sim_loading_work_mj = 0.1;
    c.sim_hysteresis_mj = 0.02;
    c.sim_mean = std::log(0.02);
    c.sim_var = 0.01;
    c.n_sim = 10;
    c.rec_mean = std::log(0.02) + recorded_shift(g.rate_mm_s);
    c.rec_var = 0.01;
    c.n_rec = g.replicates.size();
    g.cycle = c;
    set.push_back(std::move(g));
  }
  return set;
}

TEST(DiagnoseName, CyclesAreScoredAgainstEachCandidatesDissipation) {
  const Design d = one_size();
  // No effect, loops like the model's: none, one more observation per cyclic group.
  const auto plain = make_set(hidden(Mechanism::kNone, 0), d, 77);
  const auto cycled = with_cycles(plain, [](double) { return 0.0; });
  auto stripped = cycled;
  for (NameGroup& g : stripped) g.cycle.reset();
  const NameResult none = name_mechanism(cycled);
  EXPECT_EQ(none.mechanism, Mechanism::kNone) << evidence_table(none);
  EXPECT_EQ(none.observations, name_mechanism(stripped).observations + kRates.size());
  EXPECT_NE(none.notes.back().find("cycle(s) scored"), std::string::npos) << none.notes.back();
  // Stiffening with rate (A = 0.3, tau = 1 s) whose loops dissipate as that standard linear
  // solid's arm does (written out: 2 (2 (y - 1 + e^-y) - (1 - e^-y)^2) / y^2 of the loading
  // work): the rate candidates gain on none, more than from the loading curves alone.
  const auto arm = [](double rate) {
    const double y = 0.3 * kDiameterRef / rate / 1.0;
    const double e = std::exp(-y);
    const double loss = 2.0 * (2.0 * (y - 1.0 + e) - (1.0 - e) * (1.0 - e)) / (y * y);
    return std::log1p(0.3 * loss * 0.1 / 0.02);
  };
  const Hidden visco{Mechanism::kViscoelastic, 0.3, 1.0};
  const auto stiff = make_set(visco, d, 78);
  const NameResult loading_only = name_mechanism(with_cycles(stiff, [](double) { return 0.0; }));
  const NameResult with = name_mechanism(with_cycles(stiff, arm));
  EXPECT_TRUE(with.mechanism == Mechanism::kViscoelastic || with.mechanism == Mechanism::kDrainage)
      << evidence_table(with);
  // Loops that dissipate no more than the model's count against a stiffening read as an arm:
  // the rate candidates gain where the loops dissipate as the arm predicts.
  EXPECT_GT(with.of(Mechanism::kViscoelastic).delta,
            loading_only.of(Mechanism::kViscoelastic).delta + 10.0)
      << evidence_table(loading_only) << evidence_table(with);
  // The arm's loops alone, on loading curves that match the model at every rate, are not a rate
  // mechanism's: none of the candidates predicts dissipation without a stiffening, and
  // aging and size scatter need metadata these sets lack.
  const NameResult lossy = name_mechanism(with_cycles(plain, arm));
  EXPECT_GT(lossy.of(Mechanism::kNone).heldout_chi2, none.of(Mechanism::kNone).heldout_chi2 + 20.0)
      << evidence_table(lossy);
  std::cout << "viscoelastic delta: matching loops "
            << loading_only.of(Mechanism::kViscoelastic).delta << ", loops of the arm "
            << with.of(Mechanism::kViscoelastic).delta << "\n";
}

// Candidates x seeds: >= 90 % named correctly and no false mechanism on the none sets.
TEST(DiagnoseName, ConfusionMatrix) {
  constexpr std::size_t kSeeds = 3;
  std::map<std::pair<Mechanism, Mechanism>, int> matrix;
  std::size_t correct = 0, sets = 0, false_on_none = 0;
  for (const Candidate& truth : candidates()) {
    for (std::size_t k = 0; k < kSeeds; ++k) {
      const NameResult r = name_set(truth.mechanism, k, three_batches());
      ++matrix[{truth.mechanism, r.mechanism}];
      ++sets;
      const bool right = r.mechanism == truth.mechanism && r.tied.empty();
      if (right) ++correct;
      if (!right) {
        std::cout << to_string(truth.mechanism) << " seed " << k << " named "
                  << to_string(r.mechanism) << "\n"
                  << evidence_table(r);
      }
      if (truth.mechanism == Mechanism::kNone && r.mechanism != Mechanism::kNone) ++false_on_none;
    }
  }
  std::ostringstream table;
  table << "truth \\ named:";
  for (const Candidate& c : candidates()) table << " " << to_string(c.mechanism);
  for (const Candidate& t : candidates()) {
    table << "\n" << to_string(t.mechanism) << ":";
    for (const Candidate& c : candidates()) table << " " << matrix[{t.mechanism, c.mechanism}];
  }
  std::cout << table.str() << "\ncorrect " << correct << " / " << sets << "\n";
  EXPECT_GE(static_cast<double>(correct), 0.9 * static_cast<double>(sets)) << table.str();
  EXPECT_EQ(false_on_none, 0u) << table.str();
}

// Locate's input from the same set: the simulated envelope and the replicates' envelope.
std::vector<GroupInput> locate_inputs(const std::vector<NameGroup>& set) {
  std::vector<GroupInput> out;
  for (const NameGroup& g : set) {
    GroupInput in{g.param_set_id, g.protocol, std::string("loading"), g.rate_mm_s,
                  g.simulated,    {},         std::nullopt,           std::nullopt};
    for (std::size_t i = 0; i < g.simulated.size(); ++i) {
      double sum = 0.0, sum2 = 0.0;
      for (const ReplicateCurve& r : g.replicates) {
        sum += *r.force_n[i];
        sum2 += *r.force_n[i] * *r.force_n[i];
      }
      const double n = static_cast<double>(g.replicates.size());
      const double mean = sum / n;
      const double sd = std::sqrt(std::max(0.0, (sum2 - sum * sum / n) / (n - 1.0)));
      in.recorded.push_back(PointStats{
          g.replicates.size(), mean, mean > 0.0 ? std::optional<double>(sd / mean) : std::nullopt});
    }
    out.push_back(std::move(in));
  }
  return out;
}

TEST(DiagnoseModel, DrainageTimeBecomesAPermeability) {
  // k = L^2 mu / (t_d M): L = 1.1 mm, mu = 1e-3 Pa s, t_d = 1 s, M = 200 kPa -> 6.05e-15 m^2.
  EXPECT_NEAR(permeability_for_drainage_time(1.0, 1.1e-3, 2e5, 1e-3), 6.05e-15, 1e-20);
  std::vector<NameGroup> set = with_hold_times(
      make_set(hidden(Mechanism::kDrainage, 0), three_batches(), 1000), Mechanism::kDrainage);
  for (NameGroup& g : set) {
    g.sim_diameter_mm = 2.2;
    g.sim_reduced_modulus_pa = 2e5;
  }
  const NameResult r = name_mechanism(set);
  ASSERT_EQ(r.mechanism, Mechanism::kDrainage) << evidence_table(r);
  const std::vector<ModelSetting> m = model_settings(r, model_inputs(set));
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].where, "solver");
  const double t_ref = parameter(r, Mechanism::kDrainage, "t_d_ref").value;
  const double t_d = t_ref * std::pow(2.2 / r.reference.diameter_mm, 2.0);
  const nlohmann::json& drainage = m[0].run_fragment.at("mechanisms").at("drainage");
  EXPECT_EQ(drainage.at("model"), "biot");  // the solver's Biot pore fluid
  const double m_b = drainage.at("bulk_modulus_pa");
  EXPECT_DOUBLE_EQ(m_b, 1e7);
  // Consolidation's storage 1/M + 1/M_b: k = L^2 mu (1/M + 1/M_b) / t_d.
  const double k = drainage.at("permeability_m2");
  EXPECT_NEAR(k / (1.1e-3 * 1.1e-3 * 1e-3 * (1.0 / 2e5 + 1.0 / m_b) / t_d), 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(m[0].run_fragment.at("mechanisms").at("drainage").at("viscosity_pa_s"), 1e-3);
  // A < 0: the baseline is the fast limit; the network must be softened by 1 + A.
  EXPECT_NEAR(m[0].settings.at("cohesion_scale").get<double>(),
              1.0 + parameter(r, Mechanism::kDrainage, "A").value, 1e-12);
}

TEST(DiagnoseModel, ViscoelasticBondsAndInstrumentEffectsGoWhereTheyBelong) {
  NameResult r = name_set(Mechanism::kViscoelastic, 1, three_batches());  // A = +0.3
  ASSERT_EQ(r.mechanism, Mechanism::kViscoelastic) << evidence_table(r);
  std::vector<ModelSetting> m = model_settings(r, {});
  ASSERT_EQ(m.size(), 1u);
  const nlohmann::json& maxwell = m[0].run_fragment.at("mechanisms").at("maxwell");
  EXPECT_DOUBLE_EQ(maxwell.at("relaxation_time_s"),
                   parameter(r, Mechanism::kViscoelastic, "tau").value);
  EXPECT_DOUBLE_EQ(maxwell.at("stiffness_ratio"),
                   parameter(r, Mechanism::kViscoelastic, "A").value);
  // Without the model's contact-force shares: the network's bonds (the solver's default pairs,
  // so the fragment names none), said to be a guess.
  EXPECT_FALSE(maxwell.contains("pairs")) << maxwell.dump();
  EXPECT_EQ(m[0].settings.at("pairs"), nlohmann::json({"tetrapod-tetrapod"}));
  EXPECT_NE(m[0].notes.front().find("not stored"), std::string::npos) << m[0].notes.front();
  {
    // The proof's small bead (proof-model at 30 % strain): the water meso-spheres' contacts
    // carry 72 %, tetrapod-water 23 %, the network's bonds 5 %. The element goes on the pairs
    // that carry 90 %, largest first: water-water, then tetrapod-water (95 % together).
    ModelInputs in;
    in.sim_contact_shares = ContactShares{0.0486, 0.2286, 0.7228};
    const std::vector<ModelSetting> on_water = model_settings(r, in);
    ASSERT_EQ(on_water.size(), 1u);
    const nlohmann::json& w = on_water[0].run_fragment.at("mechanisms").at("maxwell");
    EXPECT_EQ(w.at("pairs"), nlohmann::json({"water-water", "tetrapod-water"})) << w.dump();
    EXPECT_NEAR(on_water[0].settings.at("load_share_of_pairs").get<double>(), 0.9514, 1e-12);
    EXPECT_NE(on_water[0].notes.front().find("water-water 72.3 %"), std::string::npos)
        << on_water[0].notes.front();
    // A bead whose network carries the load gets the issue's element on the bonds alone.
    in.sim_contact_shares = ContactShares{0.93, 0.05, 0.02};
    const nlohmann::json bonds =
        model_settings(r, in)[0].run_fragment.at("mechanisms").at("maxwell");
    EXPECT_FALSE(bonds.contains("pairs")) << bonds.dump();
  }
  {
    // Holds relaxing by B = 0.4 beyond a stiffening of A = 0.05: the element that relaxes a
    // fast-loaded standard linear solid by 0.4, ratio 0.4 / 0.6; a B below the stiffening's own
    // relaxation leaves the ratio A.
    NameResult held = r;
    for (Evidence& e : held.evidence) {
      if (e.mechanism != Mechanism::kViscoelastic) continue;
      e.parameters[0].value = 0.05;
      e.parameters.push_back({"B", "-", 0.4, 0.0, 0.95, false});
    }
    const ModelSetting s = model_settings(held, {})[0];
    EXPECT_NEAR(s.run_fragment.at("mechanisms").at("maxwell").at("stiffness_ratio").get<double>(),
                0.4 / 0.6, 1e-12);
    EXPECT_DOUBLE_EQ(s.settings.at("hold_relaxation_B").get<double>(), 0.4);
    for (Evidence& e : held.evidence) {
      if (e.mechanism == Mechanism::kViscoelastic) e.parameters[2].value = 0.01;
    }
    EXPECT_DOUBLE_EQ(model_settings(held, {})[0]
                         .run_fragment.at("mechanisms")
                         .at("maxwell")
                         .at("stiffness_ratio")
                         .get<double>(),
                     0.05);
  }
  {
    // model_inputs averages the groups' shares; a group without them does not count.
    std::vector<NameGroup> groups(3);
    groups[0].sim_contact_shares = ContactShares{0.1, 0.2, 0.7};
    groups[1].sim_contact_shares = ContactShares{0.3, 0.2, 0.5};
    const ModelInputs in = model_inputs(groups);
    ASSERT_TRUE(in.sim_contact_shares);
    EXPECT_DOUBLE_EQ(in.sim_contact_shares->tetrapod_tetrapod, 0.2);
    EXPECT_DOUBLE_EQ(in.sim_contact_shares->water_water, 0.6);
  }
  r = name_set(Mechanism::kCompliance, 0, three_batches());
  ASSERT_EQ(r.mechanism, Mechanism::kCompliance) << evidence_table(r);
  m = model_settings(r, {});
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].where, "comparison");
  EXPECT_TRUE(m[0].run_fragment.is_null());
  EXPECT_TRUE(model_settings(name_set(Mechanism::kNone, 0, three_batches()), {}).empty());
  // Aging: one parameter set per batch age, each the solver's mechanisms.aging at that age with
  // the fitted beta and the set's mean age as the reference (the three batches: 150, 320, 20 d).
  const std::vector<NameGroup> aged_set =
      make_set(hidden(Mechanism::kAging, 0), three_batches(), 1000 + 101 * 5);
  r = name_mechanism(aged_set);
  ASSERT_EQ(r.mechanism, Mechanism::kAging) << evidence_table(r);
  const ModelInputs aged_in = model_inputs(aged_set);
  EXPECT_EQ(aged_in.ages_days, (std::vector<double>{20.0, 150.0, 320.0}));
  m = model_settings(r, aged_in);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].where, "parameter set");
  const nlohmann::json& by_age = m[0].settings.at("run_fragments_by_age_days");
  ASSERT_EQ(by_age.size(), 3u) << by_age.dump();
  const nlohmann::json& old_batch = by_age.at("320").at("mechanisms").at("aging");
  EXPECT_EQ(old_batch.at("age_days"), 320.0);
  EXPECT_DOUBLE_EQ(old_batch.at("stiffening_per_day").get<double>(),
                   parameter(r, Mechanism::kAging, "beta").value);
  EXPECT_DOUBLE_EQ(old_batch.at("reference_age_days").get<double>(), *r.reference.age_days);
}

TEST(DiagnoseReport, LocateThenNameFillsTheIssueFields) {
  const std::vector<NameGroup> set = with_hold_times(
      make_set(hidden(Mechanism::kDrainage, 0), three_batches(), 1000), Mechanism::kDrainage);
  const LocateResult located = locate(locate_inputs(set));
  ASSERT_TRUE(located.significant());
  Diagnosis d;
  d.param_set_id = "p";
  d.name = name_mechanism(set);
  d.model = model_settings(d.name, model_inputs(set));
  const nlohmann::json j = report_json(located, {"sim", "rec", {}}, &d);
  EXPECT_EQ(j.at("step"), "name");
  EXPECT_EQ(j.at("mechanism"), "drainage");
  EXPECT_TRUE(j.at("named").get<bool>());
  EXPECT_GT(j.at("confidence").get<double>(), 0.5);
  EXPECT_FALSE(j.at("located").empty());
  ASSERT_EQ(j.at("parameters").size(), 2u);
  EXPECT_EQ(j.at("parameters").at(1).at("name"), "t_d_ref");
  EXPECT_EQ(j.at("parameters").at(1).at("unit"), "s");
  ASSERT_EQ(j.at("rmsle_before").size(), 18u);
  ASSERT_EQ(j.at("rmsle_after").size(), 18u);
  EXPECT_EQ(j.at("after_source"), "surrogate");
  EXPECT_EQ(j.at("evidence").size(), candidates().size());
  EXPECT_FALSE(j.at("model").at("stored_in_database").get<bool>());
  EXPECT_EQ(j.at("model").at("settings").at(0).at("mechanism"), "drainage");
  const std::string words = verdict_in_words(located, d);
  EXPECT_NE(words.find("→ water drainage through the network (poroelasticity) is missing"),
            std::string::npos)
      << words;
  EXPECT_NE(words.find("held-out RMSLE"), std::string::npos) << words;
  EXPECT_NE(report_text(located, {"sim", "rec", {}}, &d).find("mechanism: drainage"),
            std::string::npos);
  const std::string md = report_markdown(located, {"sim", "rec", {}}, &d);
  EXPECT_NE(md.find("## Show: held-out RMSLE"), std::string::npos) << md;
  EXPECT_NE(md.find("## Model"), std::string::npos) << md;

  // Named "none": the mechanism is "none" and nothing is switched on.
  Diagnosis none = d;
  none.name = name_mechanism(make_set(hidden(Mechanism::kNone, 0), three_batches(), 7));
  none.model = model_settings(none.name, {});
  const nlohmann::json jn = report_json(located, {"sim", "rec", {}}, &none);
  EXPECT_EQ(jn.at("mechanism"), "none");
  EXPECT_TRUE(jn.at("model").at("settings").empty());
  // Nothing located and nothing named: "none", and the words say so.
  const std::vector<NameGroup> none_set = make_set(hidden(Mechanism::kNone, 0), one_size(), 3);
  const LocateResult quiet = locate(locate_inputs(none_set));
  ASSERT_FALSE(quiet.significant());
  Diagnosis nothing;
  nothing.name = name_mechanism(none_set);
  ASSERT_EQ(nothing.name.mechanism, Mechanism::kNone) << evidence_table(nothing.name);
  EXPECT_EQ(report_json(quiet, {"sim", "rec", {}}, &nothing).at("mechanism"), "none");
  EXPECT_EQ(report_json(quiet, {"sim", "rec", {}}, nullptr).at("mechanism"), "none");
  EXPECT_NE(report_text(quiet, {"sim", "rec", {}}, &nothing).find("no significant missing physics"),
            std::string::npos);
  EXPECT_NE(verdict_in_words(quiet, nothing).find("→ no significant missing physics"),
            std::string::npos);

  // Aging between batches hides from Locate (the rate-group means average over the batches'
  // ages) but not from Name, which sees the batches: named although nothing is located.
  const std::vector<NameGroup> aged = make_set(hidden(Mechanism::kAging, 0), three_batches(), 77);
  const LocateResult blind = locate(locate_inputs(aged));
  ASSERT_FALSE(blind.significant());
  Diagnosis aging;
  aging.name = name_mechanism(aged);
  const nlohmann::json ja = report_json(blind, {"sim", "rec", {}}, &aging);
  EXPECT_EQ(ja.at("mechanism"), "aging") << evidence_table(aging.name);
  EXPECT_TRUE(ja.at("located").empty());
  EXPECT_EQ(verdict_in_words(blind, aging).rfind("Nothing is located in the rate-group means", 0),
            0u)
      << verdict_in_words(blind, aging);
}

// The recordings of `set` with a shape over strain the registry has no candidate for: every
// force times exp(c (0.3 - eps)), stiffer below eps = 0.3 and softer above for c > 0.
std::vector<NameGroup> with_strain_shape(std::vector<NameGroup> set, double c) {
  for (NameGroup& g : set) {
    for (ReplicateCurve& r : g.replicates) {
      for (std::size_t i = 0; i < r.force_n.size(); ++i) {
        if (r.force_n[i]) *r.force_n[i] *= std::exp(c * (0.3 - strain(i)));
      }
    }
  }
  return set;
}

TEST(DiagnoseReport, WhatTheFitLeavesIsReadByHalvesOfTheWindow) {
  // A Maxwell-like rate stiffening the surrogate has exactly: the fit leaves the scatter, and
  // the report says nothing is left.
  const std::vector<NameGroup> clean =
      make_set(hidden(Mechanism::kViscoelastic, 1), one_size(), 21);
  Diagnosis d;
  d.param_set_id = "p";
  d.name = name_mechanism(clean);
  ASSERT_NE(d.name.mechanism, Mechanism::kNone) << evidence_table(d.name);
  const LocateResult located = locate(locate_inputs(clean));
  EXPECT_TRUE(report_json(located, {"sim", "rec", {}}, &d).at("left_by_fit").is_null())
      << report_json(located, {"sim", "rec", {}}, &d).at("rmsle_after").dump();
  EXPECT_EQ(verdict_in_words(located, d).find("the fit leaves"), std::string::npos);

  // The same with a shape over strain on top (x 1.49 at eps = 0.1, x 0.67 at 0.5): whatever is
  // named, the report reads the shape the fit leaves, with its sign, in every cell it lists.
  const std::vector<NameGroup> shaped = with_strain_shape(clean, 2.0);
  Diagnosis e = d;
  e.name = name_mechanism(shaped);
  ASSERT_NE(e.name.mechanism, Mechanism::kNone) << evidence_table(e.name);
  const LocateResult shaped_located = locate(locate_inputs(shaped));
  const nlohmann::json left = report_json(shaped_located, {"sim", "rec", {}}, &e).at("left_by_fit");
  ASSERT_FALSE(left.is_null()) << evidence_table(e.name);
  EXPECT_TRUE(left.at("shape_over_strain").get<bool>()) << left.dump();
  EXPECT_EQ(left.at("halves"), nlohmann::json::parse("[[0.1, 0.3], [0.3, 0.5]]"));
  ASSERT_GE(left.at("cells").size(), 3u) << left.dump();
  for (const nlohmann::json& c : left.at("cells")) {
    // The factor's own shape over the halves is 2 x 0.2 = 0.4 in ln; the fit takes up some.
    EXPECT_GT(c.at("shape").get<double>(), 0.1) << c.dump();
    EXPECT_LT(c.at("shape").get<double>(), 0.45) << c.dump();
    EXPECT_GT(c.at("relative").get<double>(), 3.0 * c.at("floor_relative").get<double>());
  }
  const std::string words = verdict_in_words(shaped_located, e);
  EXPECT_NE(words.find("% stiffer at ε 0.1–0.3 than at 0.3–0.5, a shape over strain that no "
                       "candidate of the registry was fitted to"),
            std::string::npos)
      << words;
  EXPECT_NE(
      report_markdown(shaped_located, {"sim", "rec", {}}, &e).find("The fit leaves more than 3"),
      std::string::npos);
}

// The relative RMSLE of `key` against the recordings' mean over 0.10-0.50, from an overlay's
// curve alone.
double curve_rmsle(const nlohmann::json& curve, const char* key) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const nlohmann::json& p : curve) {
    const double eps = p.at("strain").get<double>();
    if (eps < 0.10 - 1e-9 || eps > 0.50 + 1e-9) continue;
    if (p.at(key).is_null() || p.at("recorded_n").is_null()) continue;
    const double r = std::log(p.at(key).get<double>() / p.at("recorded_n").get<double>());
    sum += r * r;
    ++n;
  }
  return n == 0 ? -1.0 : std::sqrt(sum / static_cast<double>(n));
}

TEST(DiagnoseReport, OverlaysCarryTheCurvesTheTableMeasures) {
  // Compliance hidden in three batches: 18 held-out cells (six rates x three batches).
  const std::vector<NameGroup> set =
      make_set(hidden(Mechanism::kCompliance, 0), three_batches(), 1000 + 101 * 3);
  Diagnosis d;
  d.param_set_id = "p";
  d.name = name_mechanism(set);
  ASSERT_EQ(d.name.mechanism, Mechanism::kCompliance) << evidence_table(d.name);
  const ReportContext context{"sim", "rec", {}};
  const LocateResult located = locate(locate_inputs(set));
  const nlohmann::json o = overlays_json(located, context, d);
  ASSERT_FALSE(o.is_null());
  EXPECT_EQ(o.at("mechanism"), "compliance");
  EXPECT_EQ(o.at("rmsle_window"), nlohmann::json::parse("[0.1, 0.5]"));
  ASSERT_EQ(o.at("cells").size(), d.name.rmsle.size());
  ASSERT_EQ(o.at("cells").size(), 18u);
  for (std::size_t c = 0; c < d.name.rmsle.size(); ++c) {
    const RmsleRow& row = d.name.rmsle[c];
    const nlohmann::json& cell = o.at("cells")[c];
    EXPECT_EQ(cell.at("protocol"), row.protocol);
    EXPECT_EQ(cell.at("batch"), row.batch);
    EXPECT_EQ(cell.at("replicates"), 3u);
    // The scored window 0.02-0.60 by 0.005.
    const nlohmann::json& curve = cell.at("curve");
    ASSERT_EQ(curve.size(), 117u);
    EXPECT_NEAR(curve.front().at("strain").get<double>(), 0.02, 1e-12);
    EXPECT_NEAR(curve.back().at("strain").get<double>(), 0.60, 1e-12);
    // The group and its members, to recompute the curves from the set itself.
    const NameGroup* group = nullptr;
    for (const NameGroup& g : set) {
      if (std::abs(g.rate_mm_s - row.rate_mm_s) < 1e-12) group = &g;
    }
    ASSERT_NE(group, nullptr);
    for (const nlohmann::json& p : curve) {
      const std::size_t i =
          static_cast<std::size_t>(std::lround(p.at("strain").get<double>() / 0.005));
      double sum = 0.0, lo = 1e300, hi = -1e300;
      std::size_t n = 0;
      for (const ReplicateCurve& r : group->replicates) {
        if (r.batch != row.batch) continue;
        sum += *r.force_n[i];
        lo = std::min(lo, *r.force_n[i]);
        hi = std::max(hi, *r.force_n[i]);
        ++n;
      }
      ASSERT_EQ(n, 3u);
      EXPECT_NEAR(p.at("recorded_n").get<double>(), sum / 3.0, 1e-12);
      EXPECT_DOUBLE_EQ(p.at("recorded_min_n").get<double>(), lo);
      EXPECT_DOUBLE_EQ(p.at("recorded_max_n").get<double>(), hi);
      EXPECT_DOUBLE_EQ(p.at("before_n").get<double>(), group->simulated[i]->mean_n);
      EXPECT_NEAR(p.at("before_sd_n").get<double>(), 0.08 * group->simulated[i]->mean_n, 1e-15);
      ASSERT_FALSE(p.at("after_n").is_null());
    }
    // The figure shows what the table measures: the RMSLE from the curves is the row's.
    EXPECT_NEAR(curve_rmsle(curve, "before_n"), *row.before_relative, 1e-9);
    EXPECT_NEAR(curve_rmsle(curve, "after_n"), *row.after_relative, 1e-9);
  }
  // report.json points at the figure only when one was drawn, and report.md shows it.
  EXPECT_TRUE(report_json(located, context, &d).at("overlays").is_null());
  EXPECT_EQ(report_markdown(located, context, &d).find("overlays.png"), std::string::npos);
  d.overlays_figure = "overlays.png";
  EXPECT_EQ(report_json(located, context, &d).at("overlays"),
            nlohmann::json::parse(R"({"figure": "overlays.png", "data": "overlays.json"})"));
  EXPECT_NE(report_markdown(located, context, &d)
                .find("compliance surrogate's held-out "
                      "prediction](overlays.png)"),
            std::string::npos);

  // Nothing named: the overlays show the model against the recordings, after = before.
  Diagnosis none = d;
  none.name = name_mechanism(make_set(hidden(Mechanism::kNone, 0), three_batches(), 1000));
  ASSERT_EQ(none.name.mechanism, Mechanism::kNone) << evidence_table(none.name);
  const nlohmann::json n = overlays_json(LocateResult{}, context, none);
  ASSERT_FALSE(n.is_null());
  EXPECT_EQ(n.at("mechanism"), "none");
  for (const nlohmann::json& cell : n.at("cells")) {
    for (const nlohmann::json& p : cell.at("curve")) {
      // exp(ln F) averaged over the replicates: equal to the last bits.
      const double before = p.at("before_n").get<double>();
      EXPECT_NEAR(p.at("after_n").get<double>(), before, 1e-13 * before);
    }
  }
  // Nothing held out (one rate): no overlays.
  Diagnosis one = d;
  one.name = name_mechanism({set.front()});
  ASSERT_FALSE(one.name.possible);
  EXPECT_TRUE(overlays_json(LocateResult{}, context, one).is_null());
  EXPECT_TRUE(o.at("holds").empty());  // monotonic loading only

  // A hold: each side's tests summarised per bin (mean, minimum, maximum; a test without a
  // sample in a bin left out), with the final ratio's comparison; overlays with holds alone
  // (nothing held out) are drawn too.
  LocateResult with_hold;
  PhaseGroupResult hold;
  hold.protocol = "relaxation";
  hold.phase = "hold";
  hold.rate_mm_s = 0.3;
  hold.target_strain = 0.3;
  hold.window_hi = 5.0;
  hold.curves.x = {0.01, 1.0};
  hold.curves.simulated = {{0.9, 0.8}, {0.7, std::nullopt}};
  hold.curves.recorded = {{0.5, 0.4}};
  PhaseMetricResult ratio;
  ratio.metric.name = "final_ratio";
  ratio.metric.simulated.mean = 0.8;
  ratio.metric.recorded.mean = 0.4;
  ratio.compared = true;
  ratio.z = 5.5;
  ratio.significant = true;
  hold.metrics.push_back(ratio);
  hold.sim_size_mm = 1.26;  // the model bead's size, for the panel's title
  with_hold.phase_groups.push_back(hold);
  const nlohmann::json h = overlays_json(with_hold, context, one);
  ASSERT_FALSE(h.is_null());
  EXPECT_TRUE(h.at("cells").empty());
  EXPECT_TRUE(h.at("mechanism").is_null());
  ASSERT_EQ(h.at("holds").size(), 1u);
  const nlohmann::json& c = h.at("holds")[0].at("curve");
  EXPECT_DOUBLE_EQ(c[0].at("simulated").get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(c[0].at("simulated_min").get<double>(), 0.7);
  EXPECT_DOUBLE_EQ(c[0].at("simulated_max").get<double>(), 0.9);
  EXPECT_DOUBLE_EQ(c[1].at("simulated").get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(c[1].at("recorded").get<double>(), 0.4);
  EXPECT_EQ(h.at("holds")[0].at("n_sim"), 2);
  EXPECT_DOUBLE_EQ(h.at("holds")[0].at("model_bead_size_mm").get<double>(), 1.26);
  EXPECT_EQ(h.at("holds")[0].at("final_ratio").at("z"), 5.5);
  EXPECT_TRUE(h.at("holds")[0].at("final_ratio").at("significant").get<bool>());
  EXPECT_TRUE(h.at("cycles").empty());

  // A cycle: both branches of both sides per strain bin, with the loss ratio's comparison; a
  // cycle alone makes a figure too.
  LocateResult with_cycle;
  PhaseGroupResult cycle;
  cycle.protocol = "cyclic";
  cycle.phase = "unloading";
  cycle.rate_mm_s = 1.0;
  cycle.target_strain = 0.3;
  cycle.curves.x = {0.105, 0.205};
  cycle.curves.simulated_loading = {{0.3, 0.6}, {0.4, 0.8}};
  cycle.curves.simulated = {{0.2, 0.5}, {std::nullopt, 0.7}};
  cycle.curves.recorded_loading = {{0.35, 0.7}};
  cycle.curves.recorded = {{0.1, 0.4}};
  PhaseMetricResult loss;
  loss.metric.name = "loss_ratio";
  loss.metric.simulated.mean = 0.4;
  loss.metric.recorded.mean = 0.6;
  loss.compared = true;
  loss.z = -3.0;
  cycle.metrics.push_back(loss);
  with_cycle.phase_groups.push_back(cycle);
  const nlohmann::json y = overlays_json(with_cycle, context, one);
  ASSERT_FALSE(y.is_null());
  ASSERT_EQ(y.at("cycles").size(), 1u);
  const nlohmann::json& yc = y.at("cycles")[0];
  EXPECT_EQ(yc.at("n_sim"), 2);
  EXPECT_EQ(yc.at("n_rec"), 1);
  EXPECT_EQ(yc.at("loss_ratio").at("z"), -3.0);
  const nlohmann::json& p0 = yc.at("curve")[0];
  EXPECT_DOUBLE_EQ(p0.at("strain").get<double>(), 0.105);
  EXPECT_DOUBLE_EQ(p0.at("simulated_loading").get<double>(), 0.35);
  EXPECT_DOUBLE_EQ(p0.at("simulated_unloading").get<double>(), 0.2);  // one test has it
  EXPECT_DOUBLE_EQ(p0.at("recorded_unloading_max").get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(yc.at("curve")[1].at("simulated_unloading_min").get<double>(), 0.5);
}

}  // namespace
}  // namespace tetragel::diagnose
