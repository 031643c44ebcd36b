#pragma once
// One DEM system: particles, walls, the chosen contact laws with their per-species-pair constants,
// body forces, and the time integration. Built by solver/io/scene.cpp (or the bead generator).
#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "solver/contact/laws.h"
#include "solver/contact/material.h"
#include "solver/contact/registry.h"
#include "solver/neighbor/neighbor_list.h"
#include "solver/state/particles.h"
#include "solver/walls/wall.h"

namespace tetragel {

// Constants of one species pair (or species-wall pair), computed once.
struct PairConstants {
  contact::HertzParams hertz{};
  contact::TangentialParams tangential{};
  contact::RollingParams rolling{};
  contact::CohesionParams cohesion{};
  bool cohesive = false;
  double reach_factor = 1.0;  // interaction range / (r_i + r_j): max(1, s_max / 2) when cohesive
  // Mechanisms (docs/mechanisms.md), used only when switched on in ModelSelection.
  contact::MaxwellParams maxwell{0.0, 1.0};  // stiffness 0: no Maxwell element on this pair
  bool drainage = false;                     // a fluid-network pair of the Darcy drag
  bool pore = false;  // a fluid-fluid or fluid-network pair of the pore-pressure kernel
};

// The Darcy drag between the spheres of a fluid species and those of a network species, and
// optionally the pore pressure of the fluid (an equation of state on its local volume fraction;
// without it the fluid phase is freely compressible, docs/mechanisms.md §2). The fluid spheres
// must be free spheres (not tetrapod members).
struct DrainageSettings {
  contact::DrainageParams params{1.0, 1.0, 2.0};
  SpeciesIndex fluid = 0;
  SpeciesIndex network = 0;
  std::optional<contact::PorePressureParams> pore_pressure;
};

// The Biot pore fluid (laws.h, docs/mechanisms.md §2): the water as a continuum in the pores of the
// whole assembly, with a pore pressure on every sphere row that diffuses by Darcy's law and drains
// at the bead's free surface: the rows of the reference state's outer layer (a material surface,
// moving with them; found as for a star-shaped body, System::mark_surface), except where a row is
// within its diameter of a wall (the walls are impermeable platens).
struct PoreFluidSettings {
  contact::BiotParams params{1.0, 1.0, 1.0, 1.5};
  double surface_depth_factor = 2.0;
};

// The Biot pore fluid's state summary at the last force evaluation.
struct PoreFluidStats {
  std::size_t drained_rows = 0;    // rows at the free surface (p = 0)
  double diffusion_number = 0.0;   // max over rows of dt (k/mu) M sum_j Omega_j |L_ij|: < 0.5
  double mean_pressure = 0.0;      // mixture-volume mean of p over the rows [Pa]
  double mean_abs_pressure = 0.0;  // ... of |p| [Pa]
  double max_pressure = 0.0;       // [Pa]
  double drained_volume = 0.0;     // fluid that has left through the surface since enabled [m^3]
};

// What a neighbour-list entry's contact needs that depends only on its two spheres, computed
// at each list build so the pair loop does no division for it.
struct EntryConstants {
  contact::HertzPair hertz;
  double reff;             // R* = r_i r_j / (r_i + r_j)
  double rolling_inertia;  // I_r of the epsd damping
};

struct BodyForces {
  Vec3 gravity;                     // [m/s^2]
  bool central = false;             // acceleration of magnitude central_acceleration toward centre
  Vec3 central_centre;              // [m]
  double central_acceleration = 0;  // [m/s^2]
};

struct Energies {
  double kinetic_translational = 0;
  double kinetic_rotational = 0;
  double elastic = 0;     // Hertz normal springs
  double spring = 0;      // tangential and rolling springs
  double cohesion = 0;    // cohesive potential (zero when all bonds are broken)
  double body_force = 0;  // gravity and central force potentials
  double wall_work = 0;   // work done by the moving walls on the particles since t = 0
  double pore = 0;        // pore-pressure energy of the fluid (drainage with pore pressure)
  double kinetic() const { return kinetic_translational + kinetic_rotational; }
  double potential() const { return elastic + spring + cohesion + body_force + pore; }
};

// Working memory of the pair loop (solver/engine/forces.cpp), kept between force evaluations so
// that a step does not allocate.
struct PairLoopScratch {
  // An update of sphere `sphere` by a contact evaluated on another thread's range.
  struct Deferred {
    std::uint32_t sphere;
    Vec3 force;
    Vec3 torque;
  };
  // The species-pair constants the laws read, one array per field (the vectorised loop loads
  // them with gathers, which need an element stride of at most 8 bytes).
  struct PairFields {
    std::vector<double> youngs, shear, damping, friction, rolling_friction, rolling_damping;
    std::vector<double> strength, s_eq, s_max;  // strength 0 for a pair without cohesion
    // Mechanisms: Maxwell stiffness (0: none) and its exact-update factors for the current dt.
    std::vector<double> maxwell_stiffness, maxwell_decay, maxwell_gain;
  };
  PairFields fields;
  std::vector<std::uint32_t> interacting;  // kept list entries; each range in its own slice
  std::vector<std::uint32_t> bounds;       // thread t evaluates spheres [bounds[t], bounds[t+1])
  std::size_t bounds_build = 0;            // NeighborList::builds() the bounds were made for
  int bounds_threads = 0;                  // thread count the bounds were made for (0: none yet)
  std::vector<std::vector<Deferred>> deferred;  // per thread
  // Drainage: weight sum W and coefficient c of every fluid sphere (0 for other spheres).
  std::vector<double> drainage_weight_sum, drainage_coefficient;
  // Drainage: the fluid-network pairs within the drag range (weight > 0), in list order.
  struct DrainagePair {
    std::uint32_t fluid, other;  // sphere rows
    double weight;               // w of laws.h
  };
  std::vector<DrainagePair> drainage_pairs;
  // Pore pressure: the pairs within the kernel's support, in list order, and the volume fraction
  // phi and p / phi^2 of every fluid sphere (0 for others).
  struct PorePair {
    std::uint32_t i, j;  // sphere rows
    double r;            // |x_i - x_j|
    Vec3 d;              // x_i - x_j
  };
  std::vector<PorePair> pore_pairs;
  std::vector<double> pore_phi, pore_p_over_phi2;
};

// Limits that stop a run instead of letting it produce garbage.
struct SafetyLimits {
  double max_overlap_fraction = 0.5;  // overlap / smaller radius
  double max_step_fraction = 0.05;    // |v| dt / smallest radius
  // Drainage drag: dt * (sum of a body's drag coefficients) / mass, at most this (default: no
  // limit). The drag is implicit in each half kick (docs/mechanisms.md §2): stable, and with
  // Darcy's steady flux at any value; the number sets how many iterations its solve takes. A
  // limit is for a user who wants the drag resolved in time (the relative velocity's relaxation
  // m / Gamma longer than a step).
  double max_drag_step = std::numeric_limits<double>::infinity();
};

// The implicit drag's conjugate-gradient solves since drainage was switched on.
struct DragSolveStats {
  std::uint64_t solves = 0, iterations = 0;  // iterations summed over the solves
  int max_iterations = 0;
  double mean_iterations() const {
    return solves > 0 ? static_cast<double>(iterations) / static_cast<double>(solves) : 0.0;
  }
};

// The implicit drag's solve (solver/engine/drainage_drag.cpp). A network node's generalized
// velocity: a body's V and omega (a free network sphere's v and 0).
struct DragNodeVector {
  Vec3 lin, ang;
};
// The pairs of one fluid sphere with one network node, summed: g = h sum gamma_p, c = h sum
// gamma_p a_p (a_p the member's arm from its body's centre; 0 for a free network sphere).
struct DragLink {
  std::uint32_t node;  // network node
  double g;            // [kg]
  Vec3 c;              // [kg m]
};

// The moments of a network node's pairs that its 6 x 6 block needs: g = sum s, c = sum s a and
// the Gram part Q = sum s (|a|^2 I - a a^T) = sum s [a]x^T [a]x (xx, yy, zz, xy, xz, yz).
struct DragMoments {
  double g = 0.0;
  Vec3 c;
  double q[6] = {};
  void add(double s, const Vec3& a) {  // one pair of weight s at the arm a
    g += s;
    c += a * s;
    add_gram(s, a);
  }
  void add_gram(double s, const Vec3& a) {
    q[0] += s * (a.y * a.y + a.z * a.z);
    q[1] += s * (a.x * a.x + a.z * a.z);
    q[2] += s * (a.x * a.x + a.y * a.y);
    q[3] -= s * a.x * a.y;
    q[4] -= s * a.x * a.z;
    q[5] -= s * a.y * a.z;
  }
};

class System {
 public:
  SphereArrays spheres;
  TetrapodArrays tetrapods;
  std::size_t n_free = 0;  // free spheres are rows [0, n_free); members follow
  std::vector<Wall> walls;

  std::size_t n_species = 0;
  std::vector<std::string> species_names;
  std::vector<PairConstants> pair;       // [si * n_species + sj], symmetric
  std::vector<PairConstants> wall_pair;  // [si]
  contact::ModelSelection models;
  BodyForces body_forces;
  SafetyLimits limits;
  DrainageSettings drainage;                    // used when models.drainage is kDarcy
  std::optional<PoreFluidSettings> pore_fluid;  // the Biot pore fluid, on when set

  // Forces a protocol adds on top of the contact laws (e.g. the precompaction shell), applied
  // after every force evaluation to spheres' force arrays. Empty by default.
  std::function<void(System&)> external_forces;

  double dt = 0.0;
  int threads = 1;  // threads of the pair loop (OpenMP); results are repeatable for a given count
  double skin = 0.0;
  double time = 0.0;
  std::uint64_t step_count = 0;

  NeighborList neighbors;
  std::vector<EntryConstants> entry_constants;  // parallel to neighbors.neighbors_

  // Call once after the arrays are filled: sorts particles in space (Morton order, so that
  // neighbours sit near each other in memory), derives member spheres, builds the list,
  // computes the first forces.
  void initialise();
  // Row of free sphere / tetrapod given in input position k (the sort permutes rows; results
  // are written back in input order).
  std::vector<std::uint32_t> free_row_of_input;
  std::vector<std::uint32_t> tetrapod_row_of_input;
  void step();
  // Switch a mechanism on (docs/mechanisms.md). Before initialise(), or followed by
  // refresh_neighbors() when the system runs already (the drag range may widen the list).
  // Maxwell elements on the pair (a, b), which must be cohesive; needs models.cohesion.
  void enable_maxwell(SpeciesIndex a, SpeciesIndex b, const contact::MaxwellParams& p);
  // Darcy drag between the fluid species' spheres and the network species' spheres.
  void enable_drainage(const DrainageSettings& d);
  // The Biot pore fluid on every sphere row (its kernel widens the list for every species pair).
  void enable_pore_fluid(const PoreFluidSettings& p);
  // Every elastic constant of the contact laws times `factor` (> 0): Hertz Y* and G* of every
  // species and wall pair, the cohesion strength h, a Maxwell element's stiffness. The damping
  // factor (from the restitution), friction and ranges stay, so the laws are those of the same
  // material `factor` times stiffer (aging, docs/mechanisms.md §5); the neighbour list is rebuilt
  // for its cached constants. dt is the caller's.
  void scale_stiffness(double factor);
  // Its state per row: fluid content zeta (0 in the reference state) and reference phi0, recorded
  // at the first force evaluation after enable_pore_fluid(); the pressure p of the last evaluation.
  std::vector<double> pore_fluid_content, pore_fluid_reference;
  const std::vector<double>& pore_fluid_pressure() const { return pore_fluid_.pressure; }
  PoreFluidStats pore_fluid_stats() const { return pore_fluid_.stats; }
  // check_health() refuses a larger diffusion number (the explicit update would oscillate).
  static constexpr double kPoreFluidMaxDiffusionNumber = 0.5;
  // Rebuilds the neighbour list now (histories carried), e.g. after a mechanism widened a range.
  void refresh_neighbors() { rebuild_neighbors(); }
  // Largest dt * (drag coefficient sum) / mass over the bodies (0 without drainage): above ~1 the
  // drag relaxes a relative velocity within a step (the implicit update gives the Darcy limit);
  // check_health() compares it with limits.max_drag_step.
  double drag_step_number() const;
  DragSolveStats drag_solve_stats() const { return drag_.stats; }
  // Pore pressure (drainage with pore_pressure): the volume fraction phi of every sphere row (0
  // for non-fluid rows) in the current state, and the energy sum_i V_i e_i(phi_i) (laws.h).
  std::vector<double> pore_volume_fractions() const;
  double pore_energy() const;
  // The reference phi0 of every row, recorded at the first force evaluation after
  // enable_drainage() (the prepared state); empty until then. Rows are fixed after initialise().
  std::vector<double> pore_reference;
  // Computes forces for the current state (initialise() and step() call it).
  void compute_forces();
  Energies energies() const;
  // Throws std::runtime_error naming what went wrong (NaN, overlap, runaway speed).
  void check_health() const;

  double wall_work() const { return wall_work_; }
  // The force evaluation counter: ContactHistory::current(epoch()) tells live contacts.
  std::uint64_t epoch() const { return epoch_; }
  // Live contacts between spheres (not counting walls) after the last force evaluation.
  std::size_t contact_count() const;

 private:
  void update_members();
  void rebuild_neighbors();
  void sort_spatially();
  void reduce_members();
  void half_kick();
  void kick_drift();  // half_kick() then the drift, fused
  void drift();       // positions and orientations over dt, and the walls
  // The Darcy drag over a half kick of length h, implicit: solves (M + h G) v' = M v for the
  // velocities after the explicit half kick (solver/engine/drainage_drag.cpp).
  void drainage_drag(double h);
  // The fluid-network links of the last force evaluation and the solve's blocks for h.
  void build_drag_links(double h);
  // The preconditioned residual norm that ends a drag solve, relative to the cold start's (from
  // the explicitly kicked velocities), and the iteration cap beyond which the step fails.
  static constexpr double kDragSolveTolerance = 1e-8;
  static constexpr int kDragSolveMaxIterations = 500;
  struct DragLinks {
    std::uint64_t epoch = ~std::uint64_t{0};  // force evaluation the links were built at
    double h = 0.0;                           // the half kick the blocks are for
    // Fluid spheres with a link, and their links (CSR: fluid k's are [link_offsets[k], [k+1])).
    std::vector<std::uint32_t> fluid_row, link_offsets;
    std::vector<double> fluid_mass, fluid_inv_diag;  // m_f, 1 / (m_f + sum of its links' g)
    std::vector<DragLink> links;
    // Network nodes with a link: translational row (free sphere, or n_free + body), mass, and the
    // 6 x 6 blocks (row-major): A's diagonal block, and the Cholesky factor of the Schur
    // complement's (the preconditioner).
    std::vector<std::uint32_t> node_row;
    std::vector<double> node_mass;
    std::vector<std::array<double, 36>> node_block, node_precondition;
    double coupled_mass = 0.0;
    std::vector<std::int32_t> row_fluid, row_node;  // row -> fluid / node index, -1: none
    std::vector<std::uint32_t> pair_fluid, fluid_start, fluid_fill;  // the build's sort by fluid
    std::vector<DragMoments> node_moments;  // the build's moments of A's, then S's, blocks
    std::vector<DragLink> arms;  // the build's pairs, one per arm (its c holds the arm a)
    std::vector<DragNodeVector> x, r, p, q, z, z_warm, v_star;  // the conjugate gradients, per node
    std::vector<Vec3> fluid_scratch;
    std::vector<Vec3> delta_lin, delta_ang;  // the last solve's correction (the warm start)
    DragSolveStats stats;
  };
  DragLinks drag_;
  // The Biot pore fluid's pass (solver/engine/pore_fluid.cpp): pressures and forces at each force
  // evaluation, and the fluid content's rate, integrated by advance_pore_fluid() once per step.
  struct PoreFluidScratch {
    struct Pair {
      std::uint32_t i, j;
      Vec3 d;            // x_i - x_j
      double gradient;   // W'(r) / r
      double laplacian;  // the Laplacian factor (laws.h)
    };
    std::vector<Pair> pairs;  // the list's pairs within the kernel support
    std::vector<double> volume, phi, omega, pressure, rate, big_p, diagonal;  // per row
    std::vector<char> surface;  // the reference state's outer layer (mark_surface)
    PoreFluidStats stats;
  };
  PoreFluidScratch pore_fluid_;
  void pore_fluid_forces();
  void mark_surface(const PoreFluidSettings& set);
  void advance_pore_fluid();
  double wall_work_ = 0.0;
  std::uint64_t epoch_ = 0;
  PairLoopScratch pair_scratch_;
  std::vector<double> inv_mass_;     // free spheres
  std::vector<double> inv_inertia_;  // free spheres
};

}  // namespace tetragel
