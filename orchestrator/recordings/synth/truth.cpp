#include "orchestrator/recordings/synth/truth.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "orchestrator/recordings/analysis/hertz.h"
#include "orchestrator/recordings/analysis/signal.h"
#include "orchestrator/recordings/csv.h"
#include "orchestrator/recordings/issues.h"

namespace tetragel::recordings {
namespace {

using nlohmann::json;

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

class PaperTruth final : public Truth {
 public:
  explicit PaperTruth(const PaperLawParams& p) : p_(p) {}

  BeadLaw bead(double d, double rate) const override {
    const double scale = p_.rate.factor(rate);
    const double size = (d / p_.reference_diameter_mm) * (d / p_.reference_diameter_mm);
    const PaperLawParams p = p_;
    return {[p, d, scale, size](double h) {
              if (h <= 0.0) return 0.0;
              const double eps = h / d;
              // Hertz in mm and N: Y* [N/mm^2] d^2 eps^1.5 / 3 at the reference diameter,
              // scaled by `size` like the exponential part.
              const double d_ref = p.reference_diameter_mm;
              const double hertz =
                  p.reduced_modulus_pa * 1e-6 * d_ref * d_ref * eps * std::sqrt(eps) / 3.0;
              const double exponential = p.a_n * std::exp(p.b * eps);
              const double w = smoothstep((eps - p.hertz_until_strain) /
                                          (p.exponential_from_strain - p.hertz_until_strain));
              const double blended =
                  std::exp((1.0 - w) * std::log(hertz) + w * std::log(exponential));
              return scale * size * blended;
            },
            p_.max_strain * d};
  }

  json describe() const override {
    return {{"law", "paper"},
            {"description",
             "Hertz (Eq. 4) with Y*_app below hertz_until_strain, Eq. (9) a exp(b eps) above "
             "exponential_from_strain, log-blend between; force ~ d^2 at equal strain; Y* and a "
             "scale with the rate law"},
            {"reduced_modulus_pa", p_.reduced_modulus_pa},
            {"a_n", p_.a_n},
            {"b", p_.b},
            {"reference_diameter_mm", p_.reference_diameter_mm},
            {"hertz_until_strain", p_.hertz_until_strain},
            {"exponential_from_strain", p_.exponential_from_strain},
            {"max_strain", p_.max_strain},
            {"rate_law", p_.rate.to_json()}};
  }

 private:
  PaperLawParams p_;
};

class HertzTruth final : public Truth {
 public:
  explicit HertzTruth(const HertzLawParams& p) : p_(p) {}

  BeadLaw bead(double d, double rate) const override {
    const double modulus = p_.reduced_modulus_pa * p_.rate.factor(rate);
    return {[modulus, d](double h) { return hertz_force(modulus, d * 1e-3, h * 1e-3); },
            p_.max_strain * d};
  }

  json describe() const override {
    return {{"law", "hertz"},
            {"description", "F = (Y*/3) sqrt(d) H^1.5, sphere between rigid plates (Eq. 4-5)"},
            {"reduced_modulus_pa", p_.reduced_modulus_pa},
            {"max_strain", p_.max_strain},
            {"rate_law", p_.rate.to_json()}};
  }

 private:
  HertzLawParams p_;
};

class ExponentialTruth final : public Truth {
 public:
  explicit ExponentialTruth(const ExponentialLawParams& p) : p_(p) {}

  BeadLaw bead(double d, double rate) const override {
    const double a = p_.a_n * p_.rate.factor(rate) * (d / p_.reference_diameter_mm) *
                     (d / p_.reference_diameter_mm);
    const double b = p_.b;
    return {[a, b, d](double h) { return h > 0.0 ? a * std::exp(b * h / d) : 0.0; },
            p_.max_strain * d};
  }

  json describe() const override {
    return {{"law", "exponential"},
            {"description", "F = a (d/d_ref)^2 exp(b eps) for eps > 0 (Eq. 9)"},
            {"a_n", p_.a_n},
            {"b", p_.b},
            {"reference_diameter_mm", p_.reference_diameter_mm},
            {"max_strain", p_.max_strain},
            {"rate_law", p_.rate.to_json()}};
  }

 private:
  ExponentialLawParams p_;
};

class CsvTruth final : public Truth {
 public:
  struct Table {
    std::vector<double> h, f;
  };

  CsvTruth(std::string source, Table table, double d_ref, RateLaw rate)
      : source_(std::move(source)),
        table_(std::make_shared<const Table>(std::move(table))),
        d_ref_(d_ref),
        rate_(rate) {}

  BeadLaw bead(double d, double rate) const override {
    const double scale = rate_.factor(rate) * (d / d_ref_) * (d / d_ref_);
    const double to_reference = d_ref_ / d;
    // The law shares the table, so it stays valid after the Truth is gone.
    return {[table = table_, scale, to_reference](double h) {
              if (h <= 0.0) return 0.0;
              const auto f = interpolate(table->h, table->f, h * to_reference);
              return f ? scale * std::max(0.0, *f) : 0.0;
            },
            table_->h.back() / to_reference};
  }

  json describe() const override {
    return {{"law", "csv"},
            {"file", source_},
            {"reference_diameter_mm", d_ref_},
            {"points", table_->h.size()},
            {"description",
             "tabulated force-compression curve; other diameters by similarity "
             "(same strain, force times (d/d_ref)^2)"},
            {"rate_law", rate_.to_json()}};
  }

 private:
  std::string source_;
  std::shared_ptr<const Table> table_;
  double d_ref_;
  RateLaw rate_;
};

}  // namespace

double RateLaw::factor(double rate) const {
  if (constant) return 1.0;
  const auto h = [this](double v) {
    const double x = std::pow(v, exponent);
    return x / (x + std::pow(half_rate_mm_s, exponent));
  };
  return h(rate) / h(reference_rate_mm_s);
}

json RateLaw::to_json() const {
  if (constant) return {{"kind", "constant"}};
  return {{"kind", "hill"},
          {"formula", "h(v)/h(v_ref), h(v) = v^n/(v^n + v50^n)"},
          {"n", exponent},
          {"v50_mm_s", half_rate_mm_s},
          {"v_ref_mm_s", reference_rate_mm_s}};
}

RateLaw RateLaw::rate_independent() {
  RateLaw law;
  law.constant = true;
  return law;
}

std::unique_ptr<Truth> make_paper_truth(const PaperLawParams& params) {
  return std::make_unique<PaperTruth>(params);
}

std::unique_ptr<Truth> make_hertz_truth(const HertzLawParams& params) {
  return std::make_unique<HertzTruth>(params);
}

std::unique_ptr<Truth> make_exponential_truth(const ExponentialLawParams& params) {
  return std::make_unique<ExponentialTruth>(params);
}

std::unique_ptr<Truth> load_csv_truth(const std::filesystem::path& path,
                                      double reference_diameter_mm, const RateLaw& rate) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw InvalidInput({{path.string(), std::nullopt, std::nullopt, "cannot read the file"}});
  std::ostringstream text;
  text << in.rdbuf();
  CurveResult curve = parse_curve_csv(text.str(), path.string());
  if (!curve.issues.empty()) throw InvalidInput(std::move(curve.issues));
  if (curve.compression_mm.front() < 0.0) {
    throw InvalidInput(
        {{path.string(), std::nullopt, std::nullopt, "compression must start at zero or above"}});
  }
  return std::make_unique<CsvTruth>(
      path.string(), CsvTruth::Table{std::move(curve.compression_mm), std::move(curve.force_n)},
      reference_diameter_mm, rate);
}

}  // namespace tetragel::recordings
