#pragma once
// Effective contact constants of a species pair (or a species and a wall), computed once per
// scene and never per contact. Conventions are those of LIGGGHTS 3.8.0 `hertz`.
#include <cmath>
#include <numbers>

namespace tetragel::contact {

struct ElasticMaterial {
  double youngs_modulus;  // Y [Pa]
  double poisson_ratio;   // nu [-]
};

// Y* = 1 / ((1 - nu1^2)/Y1 + (1 - nu2^2)/Y2)
inline double effective_youngs_modulus(const ElasticMaterial& a, const ElasticMaterial& b) {
  return 1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus +
                (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
}

// G* = 1 / (2(2 - nu1)(1 + nu1)/Y1 + 2(2 - nu2)(1 + nu2)/Y2)
inline double effective_shear_modulus(const ElasticMaterial& a, const ElasticMaterial& b) {
  return 1.0 / (2.0 * (2.0 - a.poisson_ratio) * (1.0 + a.poisson_ratio) / a.youngs_modulus +
                2.0 * (2.0 - b.poisson_ratio) * (1.0 + b.poisson_ratio) / b.youngs_modulus);
}

// beta = ln e / sqrt(ln^2 e + pi^2); beta = 0 for e = 1 (no damping). Always <= 0.
inline double damping_beta(double restitution) {
  if (restitution >= 1.0) return 0.0;
  const double l = std::log(restitution);
  return l / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
}

// Rayleigh time of a sphere: t_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766), G = Y / (2(1 + nu)).
inline double rayleigh_time(double radius, double density, const ElasticMaterial& m) {
  const double shear = m.youngs_modulus / (2.0 * (1.0 + m.poisson_ratio));
  return std::numbers::pi * radius * std::sqrt(density / shear) /
         (0.1631 * m.poisson_ratio + 0.8766);
}

}  // namespace tetragel::contact
