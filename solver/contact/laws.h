#pragma once
// The contact laws. Each law fills one slot of a contact (normal, tangential, rolling, cohesion)
// and is a parameter struct plus a pure function of the contact kinematics and its own history.
// The pair loop (solver/engine/forces.cpp) and the wall loop call exactly these functions.
//
// Sign conventions, for a contact between body i and partner j (another sphere or a wall):
//   n     unit normal pointing from j to i
//   dn    overlap (r_i + r_j - distance), > 0 in contact
//   vn    (v_i - v_j) . n, negative while approaching
//   vt    tangential relative velocity of the contact points (includes spin)
//   forces are those acting on i; j receives the opposite.
#include <algorithm>
#include <cmath>

#include "solver/state/vec3.h"

namespace tetragel::contact {

// ---- normal slot: Hertz with viscous damping (LIGGGHTS `model hertz`) -------------------------
struct HertzParams {
  double effective_youngs;  // Y* [Pa]
  double effective_shear;   // G* [Pa]
  double damping_factor;    // -2 sqrt(5/6) beta, >= 0 (beta from the restitution coefficient)
};

struct HertzResult {
  double force;  // normal force on i along n [N] (spring + damping; may be < 0 late in a collision)
  double kn;     // 4/3 Y* sqrt(R* dn) [N/m]
  double kt;     // 8 G* sqrt(R* dn) [N/m], the tangential stiffness the other slots use
  double gamma_t;  // tangential damping coefficient [kg/s]
};

// The part of the Hertz law fixed by the two partners (R*, m*), computed once per neighbour-list
// entry rather than per step:
//   kn = 4/3 Y* sqrt(R*) sqrt(dn),  kt = 8 G* sqrt(R*) sqrt(dn)        (St = kt, Sn = 3/2 kn)
//   gamma_n = -2 sqrt(5/6) beta sqrt(Sn m*) = c_n dn^(1/4),  gamma_t = c_t dn^(1/4)
struct HertzPair {
  double kn_coef;
  double kt_coef;
  double gamma_n_coef;
  double gamma_t_coef;
};

inline HertzPair hertz_pair(const HertzParams& p, double reff, double meff) {
  const double sr = std::sqrt(reff);
  return {(4.0 / 3.0) * p.effective_youngs * sr, 8.0 * p.effective_shear * sr,
          p.damping_factor * std::sqrt(2.0 * p.effective_youngs * sr * meff),
          p.damping_factor * std::sqrt(8.0 * p.effective_shear * sr * meff)};
}

inline HertzResult hertz(const HertzPair& c, double dn, double vn) {
  const double sd = std::sqrt(dn);
  const double qd = std::sqrt(sd);
  const double kn = c.kn_coef * sd;
  return {kn * dn - c.gamma_n_coef * qd * vn, kn, c.kt_coef * sd, c.gamma_t_coef * qd};
}

inline HertzResult hertz(const HertzParams& p, double dn, double vn, double reff, double meff) {
  return hertz(hertz_pair(p, reff, meff), dn, vn);
}

// Elastic energy stored in a Hertz contact: integral of kn(d) d dd = 8/15 Y* sqrt(R*) dn^(5/2).
inline double hertz_energy(const HertzParams& p, double dn, double reff) {
  return (8.0 / 15.0) * p.effective_youngs * std::sqrt(reff) * dn * dn * std::sqrt(dn);
}

// ---- tangential slot: incremental spring with history and Coulomb limit (LIGGGHTS `tangential
// history`). The history is the spring elongation, kept in the tangent plane.
struct TangentialParams {
  double friction;  // Coulomb coefficient mu [-]
};

inline Vec3 tangential_history(const TangentialParams& p, const Vec3& n, const Vec3& vt, double dt,
                               double kt, double gamma_t, double normal_force, Vec3& shear) {
  shear += vt * dt;
  shear -= n * dot(shear, n);
  Vec3 force = shear * (-kt);
  const double limit = p.friction * std::fabs(normal_force);
  const double f2 = norm2(force);
  // Sliding: the spring is shortened to the Coulomb limit and there is no viscous part. Written
  // as selects rather than a branch: whether a contact slides is unpredictable in a dense bed.
  const bool sliding = f2 > limit * limit;
  const double ratio = sliding ? limit / std::sqrt(f2) : 1.0;
  const double viscous = sliding ? 0.0 : gamma_t;
  shear *= ratio;
  return force * ratio - vt * viscous;
}

// ---- rolling slot: elastic-plastic spring-dashpot after Iwashita & Oda -------------------------
// epsd2 (LIGGGHTS `rolling_friction epsd2`): kr = kt R*^2, no viscous torque.
// epsd  (LIGGGHTS `rolling_friction epsd`, Ai et al. 2011): kr = 2.25 kn mu_r^2 R*^2, viscous
// torque
//       -C_r w_t with C_r = eta_r 2 sqrt(I_r kr), switched off at full mobilisation.
// Both: the spring torque is limited to mu_r R* |Fn|. The relative spin about n (torsion) is
// removed.
struct RollingParams {
  double rolling_friction;  // mu_r [-]
  double rolling_damping;   // eta_r [-] (epsd only)
};

struct RollingInput {
  Vec3 n;
  Vec3 relative_spin;  // omega_i - omega_j
  double dt;
  double reff;
  double kn;
  double kt;
  double normal_force;
  double rolling_inertia;  // I_r for epsd damping [kg m^2]
};

enum class RollingKind { kNone, kEpsd, kEpsd2 };

template <RollingKind kind>
inline Vec3 rolling_torque(const RollingParams& p, const RollingInput& in, Vec3& spring_torque) {
  static_assert(kind != RollingKind::kNone);
  const Vec3 wt = in.relative_spin - in.n * dot(in.relative_spin, in.n);
  const double kr = kind == RollingKind::kEpsd2 ? in.kt * in.reff * in.reff
                                                : 2.25 * in.kn * p.rolling_friction *
                                                      p.rolling_friction * in.reff * in.reff;
  spring_torque -= in.n * dot(spring_torque, in.n);
  spring_torque -= wt * (kr * in.dt);
  const double limit = p.rolling_friction * in.reff * std::fabs(in.normal_force);
  const double m2 = norm2(spring_torque);
  const bool mobilised = m2 > limit * limit;  // full mobilisation: no damping (both variants)
  spring_torque *= mobilised ? limit / std::sqrt(m2) : 1.0;
  if constexpr (kind == RollingKind::kEpsd) {
    const double cr =
        mobilised ? 0.0 : p.rolling_damping * 2.0 * std::sqrt(in.rolling_inertia * kr);
    return spring_torque - wt * cr;
  }
  return spring_torque;
}

// ---- cohesion slot: truncated harmonic attraction (paper Eq. 6-7, SPEC 2.2 decision) -----------
// Distances are normalised by the mean radius rbar = (r_i + r_j)/2, so s = 2 at touching.
// With s = distance / rbar:  F = 2 h (s_eq - s) rbar  for s_eq < s <= s_max (attractive, F < 0),
//                             F = 0 otherwise.
struct CohesionParams {
  double strength;  // h [N/m]
  double s_eq;      // equilibrium normalised centre distance [-]
  double s_max;     // cut-off normalised centre distance [-]
};

inline double cohesion_force(const CohesionParams& p, double distance, double rbar) {
  const double d_eq = p.s_eq * rbar;
  // A select, not an early return, so that the pair loop's block vectorises.
  const bool bonded = !(distance <= d_eq || distance > p.s_max * rbar);
  return bonded ? 2.0 * p.strength * (d_eq - distance) : 0.0;
}

// Potential with -dU/dr = cohesion_force, zero for a broken pair (beyond the cut-off) and
// -h (d_max - d_eq)^2 at equilibrium: continuous, so a bond that breaks releases no energy though
// its force drops to zero there.
inline double cohesion_energy(const CohesionParams& p, double distance, double rbar) {
  const double d_eq = p.s_eq * rbar;
  const double d_max = p.s_max * rbar;
  if (distance > d_max) return 0.0;
  const double stretch = std::max(distance - d_eq, 0.0);
  const double full = d_max - d_eq;
  return p.strength * (stretch * stretch - full * full);
}

// ---- bond viscoelasticity slot: a Maxwell element beside the cohesion (docs/mechanisms.md) -----
// A spring k_m in series with a dashpot eta = k_m tau, attached to a bonded pair (centre distance
// within the cohesion cut-off). Its state is the spring's elongation e (> 0 in tension); the
// dashpot takes up the rest of the change of the bond length r. With r changing at the rate
// rdot = vn over the step (the pair loop's half-step velocities are exactly that rate):
//   de/dt = rdot - e / tau   =>   e(t + dt) = a e(t) + rdot tau (1 - a),   a = exp(-dt / tau),
// exact for a constant rate, stable for any dt / tau. Force on i along n: F = -k_m e.
struct MaxwellParams {
  double stiffness;        // k_m [N/m]
  double relaxation_time;  // tau [s]
};

// The two factors of the exact update over one time step, fixed by tau and dt.
struct MaxwellStep {
  double decay;  // a = exp(-dt / tau)
  double gain;   // tau (1 - a) [s]
};

inline MaxwellStep maxwell_step(const MaxwellParams& p, double dt) {
  const double a = std::exp(-dt / p.relaxation_time);
  return {a, p.relaxation_time * (1.0 - a)};
}

inline double maxwell_elongation(const MaxwellStep& s, double elongation, double rdot) {
  return s.decay * elongation + s.gain * rdot;
}

inline double maxwell_force(double stiffness, double elongation) { return -stiffness * elongation; }

// Spring energy of the element (the dashpot stores none).
inline double maxwell_energy(double stiffness, double elongation) {
  return 0.5 * stiffness * elongation * elongation;
}

// ---- drainage slot: Darcy interphase drag between fluid and network spheres --------------------
// Darcy's law for the fluid a sphere of volume V_f stands for gives the force on it
//   F_f = -(mu / k) V_f (v_f - v_s),   v_s = sum_j w_fj v_j / W_f,  W_f = sum_j w_fj,
// the local network velocity averaged over the network spheres j within the drag range with the
// smooth weight w (docs/mechanisms.md derives it). Written pairwise, F_fj = -c_f w_fj (v_f - v_j)
// with c_f = (mu / k) V_f / W_f, and applied equal and opposite: momentum is conserved and the
// power c_f w_fj |v_f - v_j|^2 is always dissipated. The solver does not apply it as a force (an
// explicit drag is unstable for dt c_f w / m > 2): it is implicit in each half kick
// (solver/engine/drainage_drag.cpp).
struct DrainageParams {
  double permeability;  // k [m^2]
  double viscosity;     // mu [Pa s]
  double range_factor;  // drag range r_c = range_factor (r_f + r_j) [-]
};

// w(r) = (1 - (r / r_c)^2)^2 for r < r_c, else 0: one at the centre, zero with zero slope at r_c.
// Takes r^2 and 1 / r_c^2 (no square root, no division).
inline double drainage_weight(double r2, double inv_range2) {
  const double q = 1.0 - r2 * inv_range2;
  return q > 0.0 ? q * q : 0.0;
}

// Coefficient c_f of a fluid sphere of volume V_f whose weight sum is W_f (0: no drag).
inline double drainage_coefficient(const DrainageParams& p, double fluid_volume,
                                   double weight_sum) {
  return weight_sum > 0.0 ? p.viscosity / p.permeability * fluid_volume / weight_sum : 0.0;
}

// Force on i of the pair (i, j): -c w (v_i - v_j), c the coefficient of the pair's fluid sphere.
inline Vec3 drainage_force(double coefficient, double weight, const Vec3& relative_velocity) {
  return relative_velocity * (-coefficient * weight);
}

// ---- drainage, pore pressure: an equation of state on the local volume fraction ----------------
// Each fluid sphere i carries a pressure set by the volume fraction of spheres around it,
//   phi_i = sum_j V_j W(r_ij, h_ij)     (j over fluid and network spheres, i itself included),
// V_j the sphere volumes and W the Wendland C2 kernel of support h_ij = f_p (r_i + r_j):
//   W(r, h) = 21 / (2 pi h^3) (1 - q)^4 (1 + 4 q),  q = r / h < 1  (integral over space = 1),
//   W'(r) / r = -210 / (pi h^5) (1 - q)^3.
// The equation of state, against the sphere's reference phi0_i (its value in the prepared bead
// when the mechanism switches on), with no suction in tension:
//   p_i = K max(phi_i / phi0_i - 1, 0).
// The forces derive from the energy U = sum_i V_i e_i(phi_i) with e_i'(phi) = p_i(phi) / phi^2,
//   e_i(phi) = K [ln(phi / phi0) / phi0 + 1 / phi - 1 / phi0]   (phi > phi0, else 0),
// so F_k = -dU/dx_k is, pairwise (the symmetric SPH pressure form),
//   F_ij (on i) = -V_i V_j (p_i / phi_i^2 + p_j / phi_j^2) W'(r_ij) (x_i - x_j) / r_ij,
// with p = 0 for a network sphere: central and equal and opposite (momentum and angular
// momentum conserved exactly), conservative (energy U), repulsive where the water is compacted.
struct PorePressureParams {
  double bulk_modulus;  // K [Pa]
  double range_factor;  // f_p: kernel support h = f_p (r_i + r_j) [-]
};

inline double pore_kernel(double r, double support) {
  const double q = r / support;
  if (q >= 1.0) return 0.0;
  const double a = 1.0 - q;
  return 21.0 / (2.0 * M_PI * support * support * support) * a * a * a * a * (1.0 + 4.0 * q);
}

// W'(r) / r [1/m^5], <= 0; zero beyond the support.
inline double pore_kernel_gradient_over_r(double r, double support) {
  const double q = r / support;
  if (q >= 1.0) return 0.0;
  const double a = 1.0 - q;
  const double h2 = support * support;
  return -210.0 / (M_PI * h2 * h2 * support) * a * a * a;
}

inline double pore_pressure(double bulk_modulus, double phi, double phi0) {
  return bulk_modulus * std::max(phi / phi0 - 1.0, 0.0);
}

// e(phi) [Pa]: the energy of a fluid sphere is V e(phi); de/dphi = p / phi^2.
inline double pore_energy_density(double bulk_modulus, double phi, double phi0) {
  if (!(phi > phi0)) return 0.0;
  return bulk_modulus * (std::log(phi / phi0) / phi0 + 1.0 / phi - 1.0 / phi0);
}

// Force on i of the pair (i, j) at the separation d = x_i - x_j (|d| = r), with
// P_i = p_i / phi_i^2 (0 for a network sphere).
inline Vec3 pore_pressure_force(double vi, double vj, double pi_over_phi2, double pj_over_phi2,
                                double r, double support, const Vec3& d) {
  return d * (-vi * vj * (pi_over_phi2 + pj_over_phi2) * pore_kernel_gradient_over_r(r, support));
}

// ---- drainage, Biot pore fluid: a pore pressure that diffuses through the whole assembly --------
// The water as a continuum filling the pores of the particle assembly (docs/mechanisms.md §2,
// "The Biot pore fluid"). Every sphere row i (water and network) is an SPH particle of volume V_i
// with the kernel volume fraction phi_i = sum_j V_j W(r_ij, h_ij) above (h_ij = f_p (r_i + r_j)),
// its reference phi0_i (the prepared bead) and a fluid content zeta_i (volume of fluid gained per
// volume of mixture, 0 in the prepared bead). Biot's linear law with incompressible constituents,
// the compaction phi / phi0 - 1 standing for the volumetric strain -eps_v:
//   p_i = M (phi_i / phi0_i - 1 + zeta_i),
// M the Biot modulus (a penalty for the water's incompressibility). Darcy's law, q = -(k/mu) grad
// p, and the fluid's mass balance, d zeta / dt = -div q, give in SPH form (Brookshaw's Laplacian)
//   d zeta_i / dt = (k/mu) sum_j Omega_j 2 (p_i - p_j) r_ij^2 / (r_ij^2 + eta_ij^2) W'(r_ij) /
//   r_ij,
// Omega_j = V_j / phi_j the mixture volume of j, eta_ij = 0.1 h_ij; pairwise Omega_i dzeta_i =
// -Omega_j dzeta_j, so the fluid is conserved except where it leaves the bead: a row at the free
// surface is drained, p_i = 0 (zeta_i set to match). The pressure acts on the mixture as the body
// force -grad p (Terzaghi's effective stress: the assembly carries the rest), in the symmetric SPH
// form of the pore pressure above with p on every row:
//   F_ij (on i) = -V_i V_j (p_i / phi_i^2 + p_j / phi_j^2) W'(r_ij) (x_i - x_j) / r_ij,
// central and equal and opposite; at fixed zeta it derives from U = sum_i V_i e_i(phi_i),
//   e_i(phi) = M [ln(phi / phi0) / phi0 + (1 - zeta) (1 / phi - 1 / phi0)]   (de/dphi = p / phi^2).
// With the assembly's drained modulus M_d the consolidation coefficient is
// c = k / (mu (1 / M + 1 / M_d)): t_d ~ L^2 / c, with the square of the drainage length and 1 / k.
struct BiotParams {
  double permeability;  // k [m^2]
  double viscosity;     // mu [Pa s]
  double modulus;       // M [Pa]
  double range_factor;  // f_p: kernel support h = f_p (r_i + r_j) [-]
};

inline constexpr double kBiotLaplacianSoftening = 0.01;  // eta^2 / h^2 of the Laplacian

inline double biot_pressure(const BiotParams& p, double phi, double phi0, double zeta) {
  return p.modulus * (phi / phi0 - 1.0 + zeta);
}

// e(phi) [Pa] at fixed zeta: the energy of row i is V_i e(phi_i); de/dphi = p / phi^2.
inline double biot_energy_density(const BiotParams& p, double phi, double phi0, double zeta) {
  return p.modulus * (std::log(phi / phi0) / phi0 + (1.0 - zeta) * (1.0 / phi - 1.0 / phi0));
}

// The pair's Laplacian factor 2 r^2 / (r^2 + eta^2) W'(r) / r [1/m^5], <= 0.
inline double biot_laplacian_factor(double r, double support) {
  const double r2 = r * r;
  return 2.0 * r2 / (r2 + kBiotLaplacianSoftening * support * support) *
         pore_kernel_gradient_over_r(r, support);
}

}  // namespace tetragel::contact
