#pragma once
// The "truth" the instrument simulator samples: a force-compression law for one bead of
// diameter d at one test rate. Sources: analytic laws (the paper's reconstructed law, a Hertz
// sphere, the bare exponential), a tabulated curve from a CSV file, and solver results — one
// bead result file or a campaign's realisations (solver_truth.h).
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>

namespace tetragel::recordings {

// Force [N] against compression H [mm] (total, both plates) for one bead at one rate, defined
// for 0 <= H <= max_compression_mm; 0 for H <= 0.
struct BeadLaw {
  BeadLaw() = default;
  BeadLaw(std::function<double(double)> force, double max_compression)
      : force_n(std::move(force)), max_compression_mm(max_compression) {}

  std::function<double(double compression_mm)> force_n;
  double max_compression_mm = 0.0;
  // The truth's own unloading branch after a cyclic test's turning point (a solver run's):
  // force against compression, turning at unloading_turn_compression_mm and zero at and below
  // unloading_zero_compression_mm. Empty: the instrument simulator's UnloadingModel. The
  // instrument records its shape, F(h) / F(turn), from the loading's force at the turn.
  std::function<double(double compression_mm)> unloading_force_n;
  double unloading_turn_compression_mm = 0.0, unloading_zero_compression_mm = 0.0;
  // The truth's own hold (a solver run's): force against the real time since the hold began,
  // for 0 <= t <= hold_duration_s, at hold_compression_mm. Empty: the RelaxationModel. The
  // instrument records its relaxation, F(t) / F(0), from the loading's force at the turn.
  std::function<double(double since_hold_s)> hold_force_n;
  double hold_duration_s = 0.0, hold_compression_mm = 0.0;
};

class Truth {
 public:
  virtual ~Truth() = default;
  virtual BeadLaw bead(double diameter_mm, double rate_mm_s) const = 0;
  // The law of replicate k (1-based) at a rate. A truth made of several realisations gives the
  // replicates different ones; a single law serves every replicate.
  virtual BeadLaw replicate_bead(int /*replicate*/, double diameter_mm, double rate_mm_s) const {
    return bead(diameter_mm, rate_mm_s);
  }
  // The diameter of the bead behind replicate k's law at a rate, for truths that come from one
  // bead (a solver result: its initial height); nullopt for laws that hold at any diameter.
  virtual std::optional<double> replicate_diameter_mm(int /*replicate*/,
                                                      double /*rate_mm_s*/) const {
    return std::nullopt;
  }
  // The test rate the truth was made at, for truths that come from one (solver results).
  virtual std::optional<double> native_rate_mm_s() const { return std::nullopt; }
  // Everything needed to rebuild the law (written into synthetic manifests).
  virtual nlohmann::json describe() const = 0;
};

// How the stiffness depends on the test rate: a Hill curve normalised at a reference rate,
//   factor(v) = h(v) / h(v_ref),  h(v) = v^n / (v^n + v50^n).
// The defaults reproduce the paper's reduced apparent modulus, 190 kPa at 0.10 mm/s rising to
// 562 kPa at 3.00 mm/s with 97% of the plateau reached at 0.50 mm/s (n and v50 solved from
// these three conditions; the paper gives the range and the plateau, not a law).
struct RateLaw {
  double exponent = 2.57;
  double half_rate_mm_s = 0.130;
  double reference_rate_mm_s = 3.0;
  // Rate-independent law (factor 1 at every rate).
  bool constant = false;
  double factor(double rate_mm_s) const;
  nlohmann::json to_json() const;
  static RateLaw rate_independent();
};

// The paper's force-strain behaviour reconstructed from its published fits:
//   Hertz between plates (Eq. 4) with Y*(v) below eps1 (the paper: Hertz valid to ~7.5%),
//   the exponential law of Eq. (9), F = a(v) exp(b eps), above eps2,
//   a smooth blend of the logarithms in between (smoothstep weight), so that the slope of
//   ln F decreases monotonically from the Hertz 1.5/eps to the exponential b.
// Rate dependence: both Y* and a scale with RateLaw::factor (Eq. 9's a = 0.023 N is the
// 3.00 mm/s value); bead size: force at a given strain scales with d^2 (stress times area),
// which Hertz obeys exactly.
struct PaperLawParams {
  double reduced_modulus_pa = 562e3;  // Y*_app at the reference rate
  double a_n = 0.023;                 // Eq. (9) at the reference rate and diameter
  double b = 6.551;
  double reference_diameter_mm = 2.22;
  double hertz_until_strain = 0.075;
  double exponential_from_strain = 0.15;
  double max_strain = 0.70;
  RateLaw rate;
};
std::unique_ptr<Truth> make_paper_truth(const PaperLawParams& params = {});

// Pure Hertz sphere between rigid plates, F = (Y*/3) sqrt(d) H^{3/2}.
struct HertzLawParams {
  double reduced_modulus_pa = 562e3;  // at the reference rate
  double max_strain = 0.60;
  RateLaw rate = RateLaw::rate_independent();
};
std::unique_ptr<Truth> make_hertz_truth(const HertzLawParams& params);

// The bare exponential F = a(v) (d/d_ref)^2 exp(b eps) for eps > 0. It jumps to a at contact,
// which no real bead does; offered because it is the published law itself.
struct ExponentialLawParams {
  double a_n = 0.023;
  double b = 6.551;
  double reference_diameter_mm = 2.22;
  double max_strain = 0.70;
  RateLaw rate;
};
std::unique_ptr<Truth> make_exponential_truth(const ExponentialLawParams& params);

// A tabulated curve: a CSV with a compression column ("displacement"/"compression" in mm) and
// a force column (N), measured or simulated on a bead of `reference_diameter_mm`. Other
// diameters follow by similarity (same strain, force times (d/d_ref)^2); the rate law scales
// the force. Throws InvalidInput naming file, line and column for a malformed table.
std::unique_ptr<Truth> load_csv_truth(const std::filesystem::path& path,
                                      double reference_diameter_mm, const RateLaw& rate);

}  // namespace tetragel::recordings
