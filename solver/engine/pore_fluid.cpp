// The Biot pore fluid (solver/contact/laws.h, docs/mechanisms.md §2): every sphere row carries a
// pore pressure p_i = M (phi_i / phi0_i - 1 + zeta_i) that pushes on the mixture as -grad p, while
// the fluid content zeta_i diffuses by Darcy's law and leaves the bead at its free surface.
//
// One serial pass over the neighbour list gives the kernel volume fractions; a second gives the
// pressure forces and the fluid content's rate. The rate is integrated explicitly once per step
// (advance_pore_fluid, forward Euler), which is stable while the diffusion number
// dt (k/mu) M sum_j Omega_j |L_ij| stays below 1/2 (check_health refuses more).
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "solver/engine/system.h"

namespace tetragel {

void System::enable_pore_fluid(const PoreFluidSettings& p) {
  const contact::BiotParams& b = p.params;
  if (!(b.permeability > 0.0) || !(b.viscosity > 0.0) || !(b.modulus > 0.0) ||
      !std::isfinite(b.modulus) || !(b.range_factor >= 1.0) || !(b.range_factor <= 4.0))
    throw std::invalid_argument(
        "Biot pore fluid: permeability > 0, viscosity > 0, modulus > 0 (finite) and 1 <= range "
        "factor <= 4 required");
  if (!(p.surface_depth_factor > 0.0) || !std::isfinite(p.surface_depth_factor))
    throw std::invalid_argument("Biot pore fluid: surface depth factor > 0 required");
  pore_fluid = p;
  pore_fluid_content.clear();  // the reference, content and surface: at the next evaluation
  pore_fluid_reference.clear();
  pore_fluid_.surface.clear();
  pore_fluid_.stats = {};
}

// The rows of the bead's outer layer, found as for a star-shaped body: the directions from the
// rows' centroid binned (2 m^2 bins equal in area, m ~ (N^(2/3) / 2)^(1/2), a few surface rows
// each), a row within surface_depth_factor x the largest radius of its bin's outermost row.
void System::mark_surface(const PoreFluidSettings& set) {
  const SphereArrays& sp = spheres;
  const std::size_t n = sp.size();
  PoreFluidScratch& s = pore_fluid_;
  Vec3 centre{};
  double r_max = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    centre += sp.position[i];
    r_max = std::max(r_max, sp.radius[i]);
  }
  centre = centre * (n > 0 ? 1.0 / static_cast<double>(n) : 0.0);
  const auto m = static_cast<std::size_t>(
      std::max(2.0, std::round(std::sqrt(0.5 * std::cbrt(static_cast<double>(n) * n)))));
  auto bin_of = [&](const Vec3& d, double r) {
    const double c = r > 0.0 ? std::clamp(d.z / r, -1.0, 1.0) : 0.0;  // equal area in cos(theta)
    const auto bc = std::min(m - 1, static_cast<std::size_t>(0.5 * (c + 1.0) * m));
    const double az = std::atan2(d.y, d.x) / (2.0 * M_PI) + 0.5;
    const auto ba = std::min(2 * m - 1, static_cast<std::size_t>(az * 2.0 * m));
    return bc * 2 * m + ba;
  };
  std::vector<double> bin_reach(2 * m * m, 0.0);  // the outermost distance of each bin
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 d = sp.position[i] - centre;
    const double r = norm(d);
    double& reach = bin_reach[bin_of(d, r)];
    reach = std::max(reach, r);
  }
  const double depth = set.surface_depth_factor * r_max;
  s.surface.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 d = sp.position[i] - centre;
    const double r = norm(d);
    s.surface[i] = r >= bin_reach[bin_of(d, r)] - depth;
  }
}

void System::pore_fluid_forces() {
  const PoreFluidSettings& set = *pore_fluid;
  const contact::BiotParams& b = set.params;
  SphereArrays& sp = spheres;
  const NeighborList& nl = neighbors;
  const std::size_t n = sp.size();
  PoreFluidScratch& s = pore_fluid_;
  const double fp = b.range_factor;

  // Kernel volume fractions, each row's own volume included; the pairs within the support are
  // kept with their kernel gradient and Laplacian factor for the second pass.
  if (s.volume.size() != n) {  // rows and radii are fixed after initialise()
    s.volume.resize(n);
    for (std::size_t i = 0; i < n; ++i) s.volume[i] = sphere_volume(sp.radius[i]);
  }
  s.phi.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    s.phi[i] = s.volume[i] * contact::pore_kernel(0.0, 2.0 * fp * sp.radius[i]);
  s.pairs.clear();
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t k = nl.offsets_[i]; k < nl.offsets_[i + 1]; ++k) {
      const std::uint32_t j = nl.neighbors_[k];
      const Vec3 d = sp.position[i] - sp.position[j];
      const double r2 = norm2(d);
      const double h = fp * (sp.radius[i] + sp.radius[j]);
      if (r2 >= h * h) continue;
      const double r = std::sqrt(r2);
      const double w = contact::pore_kernel(r, h);
      s.phi[i] += s.volume[j] * w;
      s.phi[j] += s.volume[i] * w;
      const double gradient = contact::pore_kernel_gradient_over_r(r, h);
      s.pairs.push_back(
          {static_cast<std::uint32_t>(i), j, d, gradient, contact::biot_laplacian_factor(r, h)});
    }
  if (pore_fluid_reference.size() != n) {
    pore_fluid_reference = s.phi;
    pore_fluid_content.assign(n, 0.0);
  }

  // The free surface (drained, p = 0): the outer layer of the star-shaped bead in the reference
  // state, a material surface that moves with its rows, wherever it does not touch a wall.
  if (s.surface.size() != n) mark_surface(set);
  s.pressure.assign(n, 0.0);
  s.omega.resize(n);
  s.stats.drained_rows = 0;
  double mixture_volume = 0.0, pressure_volume = 0.0, abs_volume = 0.0, max_p = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    // A row in contact with a platen, or nearly (within its diameter), is sealed by it.
    const double seal = 2.0 * sp.radius[i];
    bool at_wall = false;
    for (const Wall& w : walls) at_wall = at_wall || dot(sp.position[i] - w.point, w.normal) < seal;
    const double compaction = s.phi[i] / pore_fluid_reference[i] - 1.0;
    const double omega = s.omega[i] = s.volume[i] / s.phi[i];  // the row's mixture volume
    if (s.surface[i] && !at_wall) {
      ++s.stats.drained_rows;
      s.stats.drained_volume += omega * (pore_fluid_content[i] + compaction);  // what leaves
      pore_fluid_content[i] = -compaction;
    }
    s.pressure[i] =
        contact::biot_pressure(b, s.phi[i], pore_fluid_reference[i], pore_fluid_content[i]);
    mixture_volume += omega;
    pressure_volume += omega * s.pressure[i];
    abs_volume += omega * std::fabs(s.pressure[i]);
    max_p = std::max(max_p, s.pressure[i]);
  }
  s.stats.mean_pressure = mixture_volume > 0.0 ? pressure_volume / mixture_volume : 0.0;
  s.stats.mean_abs_pressure = mixture_volume > 0.0 ? abs_volume / mixture_volume : 0.0;
  s.stats.max_pressure = max_p;

  // Forces, and the fluid content's rate with its diagonal (the diffusion number). A drained row
  // takes its inflow too: the next evaluation counts it as drained when it resets the row.
  const double kappa = b.permeability / b.viscosity;
  s.rate.assign(n, 0.0);
  s.big_p.resize(n);
  std::vector<double>& diagonal = s.diagonal;
  diagonal.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) s.big_p[i] = s.pressure[i] / (s.phi[i] * s.phi[i]);
  for (const PoreFluidScratch::Pair& q : s.pairs) {
    const std::uint32_t i = q.i, j = q.j;
    // F_ij = -V_i V_j (P_i + P_j) W'(r) / r (x_i - x_j), P = p / phi^2 (laws.h).
    const Vec3 f = q.d * (-s.volume[i] * s.volume[j] * (s.big_p[i] + s.big_p[j]) * q.gradient);
    sp.force[i] += f;
    sp.force[j] -= f;
    const double dp = s.pressure[i] - s.pressure[j];
    s.rate[i] += kappa * s.omega[j] * dp * q.laplacian;
    s.rate[j] -= kappa * s.omega[i] * dp * q.laplacian;
    diagonal[i] -= s.omega[j] * q.laplacian;
    diagonal[j] -= s.omega[i] * q.laplacian;
  }
  double number = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    number = std::max(number, dt * kappa * b.modulus * diagonal[i]);
  s.stats.diffusion_number = number;
}

void System::advance_pore_fluid() {
  if (!pore_fluid || pore_fluid_content.size() != pore_fluid_.rate.size()) return;
  for (std::size_t i = 0; i < pore_fluid_content.size(); ++i)
    pore_fluid_content[i] += dt * pore_fluid_.rate[i];
}

}  // namespace tetragel
