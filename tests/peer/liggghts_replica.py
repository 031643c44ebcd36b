"""A small, slow re-implementation of the LIGGGHTS 3.8.0 contact laws used by the peer cases.

Why it exists: the peer check compares tetragel against LIGGGHTS, but a mismatch alone does not
say *which* convention differs. This replica writes down, in one readable place, what LIGGGHTS
actually computes for `model hertz tangential history rolling_friction epsd2` (pair_gran and
fix wall/gran primitive) and for `fix nve/sphere`. It reads the same scene JSON that tetragel
reads, so agreement between the replica and LIGGGHTS (running the .in deck) also shows that the
deck and the JSON describe the same scene. README.md lists the conventions with their sources.

Only what the peer cases need: free spheres, static planar walls, no gravity fields other than a
uniform one, no cohesion, no tetrapods.
"""

import math

import numpy as np

# LIGGGHTS hard-codes this factor in NormalModel<HERTZ> (normal_model_hertz.h).
SQRT_FIVE_SIXTHS = math.sqrt(5.0 / 6.0)
# fix nve/sphere: moment of inertia of a solid sphere, I = 0.4 m r^2.
INERTIA_FACTOR = 0.4


def effective_youngs(y1, nu1, y2, nu2):
    """Y* = 1 / ((1 - nu1^2)/Y1 + (1 - nu2^2)/Y2)  (MODEL_PARAMS::createYeff)."""
    return 1.0 / ((1.0 - nu1 ** 2) / y1 + (1.0 - nu2 ** 2) / y2)


def effective_shear(y1, nu1, y2, nu2):
    """G* = 1 / (2(2 - nu1)(1 + nu1)/Y1 + 2(2 - nu2)(1 + nu2)/Y2)  (MODEL_PARAMS::createGeff)."""
    return 1.0 / (2.0 * (2.0 - nu1) * (1.0 + nu1) / y1 + 2.0 * (2.0 - nu2) * (1.0 + nu2) / y2)


def damping_beta(restitution):
    """beta = ln e / sqrt(ln^2 e + pi^2), negative for e < 1 (MODEL_PARAMS::createBetaEff)."""
    log_e = math.log(restitution)
    return log_e / math.sqrt(log_e ** 2 + math.pi ** 2)


class ContactLaw:
    """Pair-type constants of one contact (sphere-sphere or sphere-wall)."""

    def __init__(self, y_eff, g_eff, restitution, friction, rolling_friction):
        self.y_eff = y_eff
        self.g_eff = g_eff
        self.beta = damping_beta(restitution)
        self.friction = friction
        self.rolling_friction = rolling_friction


class Contact:
    """History of one touching contact (LIGGGHTS zeroes shear and rolling torque as soon as the
    surfaces separate), plus diagnostics for the sanity printout."""

    def __init__(self):
        self.shear = np.zeros(3)  # tangential displacement, m
        self.rolling_torque = np.zeros(3)  # epsd2 spring torque, N m
        self.max_overlap_ratio = 0.0  # max of overlap / smaller radius
        self.steps = 0
        self.first_normal = None  # en (from j to i) when the surfaces first touched
        self.last_normal = None  # en at the last step in contact


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1],
                     a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


# Deliberate departures from LIGGGHTS, each a convention another DEM code might reasonably
# choose. They are off by default; run_peer.py uses them to say which convention a mismatching
# code most likely follows, and README.md lists how strongly each one moves the peer results.
VARIANTS = {
    "lever_arm_r": "lever arm r instead of the contact radius r - delta/2",
    "wall_lever_distance": "wall lever arm r - delta (centre to plane) instead of r - delta/2",
    "coulomb_elastic_fn": "Coulomb and rolling caps from the elastic normal force only",
    "limit_force": "normal force clamped at zero (LIGGGHTS keyword limitForce on)",
    "no_tangential_damping": "no tangential dashpot (LIGGGHTS keyword tangential_damping off)",
    "damping_always": "tangential dashpot also while sliding",
    "shear_keep_magnitude": "history rotated onto the tangent plane keeping its length",
    "force_increment": "tangential spring as a force increment dF = -kt vt dt",
    "wall_rolling_omega": "wall rolling uses omega, not (r - delta/2)/(r - delta) omega",
    "rolling_projected": "rolling-torque history projected onto the tangent plane each step",
    "symplectic_euler": "semi-implicit Euler instead of velocity Verlet",
    "half_dt": "velocity Verlet with half the time step (discretisation error of the scene)",
}


def contact_force(law, en, dist, delta_vec, radius_i, radius_j, mass_eff, r_eff, v_rel, omega_i,
                  omega_j, contact, dt, shear_update, is_wall, variant=frozenset()):
    """Force on i and the torques on i and j of one touching contact, as LIGGGHTS 3.8.0 does it
    (unless `variant` names departures from VARIANTS).

    en points from j to i, dist is the centre distance (for a wall: centre-to-plane distance),
    delta_vec = dist * en. Returns (force_i, torque_i, torque_j, fn) where fn is the signed
    normal force magnitude (damping included).
    """
    # SurfaceModel<SURFACE_DEFAULT>: relative velocities at the contact.
    vn = float(v_rel @ en)
    vt = v_rel - vn * en
    if is_wall:
        deltan = radius_i - dist
        cri = radius_i if "lever_arm_r" in variant else radius_i - 0.5 * deltan
        if "wall_lever_distance" in variant:
            cri = dist
        crj = 0.0
        wr = cri * omega_i / dist
    else:
        deltan = radius_i + radius_j - dist
        cri = radius_i - 0.5 * deltan
        crj = radius_j - 0.5 * deltan
        if "lever_arm_r" in variant:
            cri, crj = radius_i, radius_j
        wr = (cri * omega_i + crj * omega_j) / dist
    vtr = vt + _cross(delta_vec, wr)

    # NormalModel<HERTZ>.
    sqrtval = math.sqrt(r_eff * deltan)
    sn = 2.0 * law.y_eff * sqrtval
    st = 8.0 * law.g_eff * sqrtval
    kn = 4.0 / 3.0 * law.y_eff * sqrtval
    kt = st
    gamman = -2.0 * SQRT_FIVE_SIXTHS * law.beta * math.sqrt(sn * mass_eff)
    gammat = -2.0 * SQRT_FIVE_SIXTHS * law.beta * math.sqrt(st * mass_eff)
    fn = kn * deltan - gamman * vn  # limitForce off (the default): may turn attractive
    if "limit_force" in variant:
        fn = max(fn, 0.0)
    force_i = fn * en
    fn_cap = kn * deltan if "coulomb_elastic_fn" in variant else fn

    # TangentialModel<TANGENTIAL_HISTORY>: integrate, project onto the tangent plane, cap.
    if "no_tangential_damping" in variant:
        gammat = 0.0
    if "force_increment" in variant:
        # contact.shear holds the spring force here, not the displacement.
        if shear_update:
            old = contact.shear - float(contact.shear @ en) * en
            contact.shear = old - kt * vtr * dt
        ft = contact.shear.copy()
        ft_shear = float(np.linalg.norm(ft))
        ft_friction = law.friction * abs(fn_cap)
        if ft_shear > ft_friction:
            ft = ft * (ft_friction / ft_shear)
            contact.shear = ft.copy()
            if "damping_always" in variant:
                ft = ft - gammat * vtr
        else:
            ft = ft - gammat * vtr
    else:
        if shear_update and "shear_keep_magnitude" in variant:
            rotated = contact.shear - float(contact.shear @ en) * en
            if np.linalg.norm(rotated) > 0.0:
                rotated *= np.linalg.norm(contact.shear) / np.linalg.norm(rotated)
            contact.shear = rotated + vtr * dt  # vtr is tangential already
        elif shear_update:
            contact.shear = contact.shear + vtr * dt
            contact.shear = contact.shear - float(contact.shear @ en) * en
        ft = -kt * contact.shear
        ft_shear = kt * float(np.linalg.norm(contact.shear))
        ft_friction = law.friction * abs(fn_cap)
        if ft_shear > ft_friction:
            if np.linalg.norm(contact.shear) != 0.0:
                ft = ft * (ft_friction / ft_shear)
                contact.shear = -ft / kt
            else:
                ft = np.zeros(3)
            if "damping_always" in variant:
                ft = ft - gammat * vtr
        else:
            ft = ft - gammat * vtr  # tangential damping only while sticking
    force_i = force_i + ft
    tor = _cross(en, ft)
    torque_i = -cri * tor
    torque_j = -crj * tor

    # RollingModel<ROLLING_EPSD2>: elastic-plastic spring, no dashpot, torsion removed.
    if is_wall:
        w_roll = omega_i if "wall_rolling_omega" in variant else wr
    else:
        w_roll = omega_i - omega_j
    w_roll_t = w_roll - float(w_roll @ en) * en
    kr = kt * r_eff * r_eff
    old_torque = contact.rolling_torque
    if "rolling_projected" in variant:
        old_torque = old_torque - float(old_torque @ en) * en
    r_torque = old_torque + kr * dt * w_roll_t
    r_torque_max = abs(fn_cap) * r_eff * law.rolling_friction
    r_torque_mag = float(np.linalg.norm(r_torque))
    if r_torque_mag > r_torque_max:
        r_torque = r_torque * (r_torque_max / r_torque_mag)
    contact.rolling_torque = r_torque  # epsd2 stores it even when the shear is frozen (setup)
    torque_i = torque_i - r_torque
    torque_j = torque_j + r_torque

    if contact.first_normal is None:
        contact.first_normal = en.copy()
    contact.last_normal = en.copy()
    contact.max_overlap_ratio = max(contact.max_overlap_ratio,
                                    deltan / (radius_i if is_wall else min(radius_i, radius_j)))
    return force_i, torque_i, torque_j, fn


class Replica:
    SUPPORTED_MODELS = {"normal": "hertz", "tangential": "history", "rolling": "epsd2",
                        "cohesion": "none"}

    def __init__(self, scene, variant=frozenset()):
        unknown = set(variant) - set(VARIANTS)
        if unknown:
            raise ValueError(f"unknown replica variants {sorted(unknown)}")
        self.variant = frozenset(variant)
        self.scene = scene
        for slot, law in scene.get("models", {}).items():
            if self.SUPPORTED_MODELS.get(slot) != law:
                raise ValueError(f"the replica implements {self.SUPPORTED_MODELS}, "
                                 f"not models/{slot} = {law!r}")
        for key in ("tetrapods", "central_force"):
            if scene.get(key):
                raise ValueError(f"the replica does not support '{key}'")
        time = scene["time"]
        self.dt = float(time["dt"])
        self.steps = int(time["steps"])
        if "half_dt" in self.variant:
            self.dt *= 0.5
            self.steps *= 2
        species = {s["name"]: s for s in scene["species"]}
        self.species = species

        spheres = scene["spheres"]
        self.n = len(spheres)
        self.x = np.array([s["position"] for s in spheres], dtype=float)
        self.v = np.array([s["velocity"] for s in spheres], dtype=float)
        self.omega = np.array([s.get("angular_velocity", [0, 0, 0]) for s in spheres], dtype=float)
        self.radius = np.array([s["radius"] for s in spheres], dtype=float)
        self.kind = [s["species"] for s in spheres]
        density = np.array([species[k]["density"] for k in self.kind], dtype=float)
        self.mass = density * 4.0 / 3.0 * math.pi * self.radius ** 3
        self.inertia = INERTIA_FACTOR * self.mass * self.radius ** 2
        self.gravity = np.array(scene.get("gravity", [0.0, 0.0, 0.0]), dtype=float)

        self.pair_laws = {}
        for p in scene.get("pairs", []):
            a, b = p["species"]
            sa, sb = species[a], species[b]
            law = ContactLaw(
                effective_youngs(sa["youngs_modulus"], sa["poisson_ratio"], sb["youngs_modulus"],
                                 sb["poisson_ratio"]),
                effective_shear(sa["youngs_modulus"], sa["poisson_ratio"], sb["youngs_modulus"],
                                sb["poisson_ratio"]),
                p["restitution"], p["friction"], p.get("rolling_friction", 0.0))
            self.pair_laws[(a, b)] = law
            self.pair_laws[(b, a)] = law
        wm = scene.get("wall_material")
        self.wall_laws = {}
        for p in scene.get("wall_pairs", []):
            s = species[p["species"]]
            self.wall_laws[p["species"]] = ContactLaw(
                effective_youngs(s["youngs_modulus"], s["poisson_ratio"], wm["youngs_modulus"],
                                 wm["poisson_ratio"]),
                effective_shear(s["youngs_modulus"], s["poisson_ratio"], wm["youngs_modulus"],
                                wm["poisson_ratio"]),
                p["restitution"], p["friction"], p.get("rolling_friction", 0.0))
        self.walls = []
        for w in scene.get("walls", []):
            normal = np.array(w["normal"], dtype=float)
            self.walls.append((np.array(w["point"], dtype=float), normal / np.linalg.norm(normal),
                               np.array(w.get("velocity", [0, 0, 0]), dtype=float)))
        for w in self.walls:
            if np.any(w[2] != 0.0):
                raise ValueError("the replica supports static walls only")

        self.pair_contacts = {}
        self.wall_contacts = {}
        self.finished_contacts = []
        self.force = np.zeros((self.n, 3))
        self.torque = np.zeros((self.n, 3))

    def _end_contact(self, kind, table, key):
        if key in table:
            self.finished_contacts.append((kind, key, table.pop(key)))

    def compute_forces(self, shear_update):
        self.force = self.mass[:, None] * self.gravity[None, :]
        self.torque = np.zeros((self.n, 3))
        for i in range(self.n):
            for j in range(i + 1, self.n):
                delta = self.x[i] - self.x[j]
                dist = float(np.linalg.norm(delta))
                if dist >= self.radius[i] + self.radius[j]:
                    self._end_contact("pair", self.pair_contacts, (i, j))
                    continue
                contact = self.pair_contacts.setdefault((i, j), Contact())
                contact.steps += 1
                law = self.pair_laws[(self.kind[i], self.kind[j])]
                r_eff = self.radius[i] * self.radius[j] / (self.radius[i] + self.radius[j])
                m_eff = self.mass[i] * self.mass[j] / (self.mass[i] + self.mass[j])
                f, ti, tj, _ = contact_force(law, delta / dist, dist, delta, self.radius[i],
                                             self.radius[j], m_eff, r_eff, self.v[i] - self.v[j],
                                             self.omega[i], self.omega[j], contact, self.dt,
                                             shear_update, is_wall=False, variant=self.variant)
                self.force[i] += f
                self.force[j] -= f
                self.torque[i] += ti
                self.torque[j] += tj
        for w, (point, normal, _) in enumerate(self.walls):
            for i in range(self.n):
                dist = float((self.x[i] - point) @ normal)
                if dist >= self.radius[i]:
                    self._end_contact("wall", self.wall_contacts, (w, i))
                    continue
                contact = self.wall_contacts.setdefault((w, i), Contact())
                contact.steps += 1
                law = self.wall_laws[self.kind[i]]
                f, ti, _, _ = contact_force(law, normal, dist, dist * normal, self.radius[i], 0.0,
                                            self.mass[i], self.radius[i], self.v[i],
                                            self.omega[i], np.zeros(3), contact, self.dt,
                                            shear_update, is_wall=True, variant=self.variant)
                self.force[i] += f
                self.torque[i] += ti

    def run(self):
        # fix nve/sphere is velocity Verlet: the forces of step n+1 see x(n+1) and the
        # half-kicked velocities v(n) + dt/2 a(n); the run's setup evaluates forces once
        # without advancing any contact history.
        half = 0.5 * self.dt
        self.compute_forces(shear_update=False)
        if "symplectic_euler" in self.variant:
            for _ in range(self.steps):
                self.compute_forces(shear_update=True)
                self.v += self.dt * self.force / self.mass[:, None]
                self.omega += self.dt * self.torque / self.inertia[:, None]
                self.x += self.dt * self.v
            return self
        for _ in range(self.steps):
            self.v += half * self.force / self.mass[:, None]
            self.x += self.dt * self.v
            self.omega += half * self.torque / self.inertia[:, None]
            self.compute_forces(shear_update=True)
            self.v += half * self.force / self.mass[:, None]
            self.omega += half * self.torque / self.inertia[:, None]
        return self

    def contacts_open_at_end(self):
        return len(self.pair_contacts) + len(self.wall_contacts)

    def all_contacts(self):
        """(kind, key, Contact) of every contact seen: kind "pair" with key (i, j) or "wall"
        with key (w, i); finished ones first."""
        return (list(self.finished_contacts) +
                [("pair", k, c) for k, c in self.pair_contacts.items()] +
                [("wall", k, c) for k, c in self.wall_contacts.items()])
