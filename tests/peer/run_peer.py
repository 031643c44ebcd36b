#!/usr/bin/python3
"""Peer check: run one scene in LIGGGHTS 3.8.0 and in tetragel-solver, compare the rebound.

    run_peer.py --case A --solver build/bin/tetragel-solver   # tetragel against LIGGGHTS
    run_peer.py --case B --replica                            # liggghts_replica.py against LIGGGHTS
    run_peer.py --case A --sensitivity                        # what the check can detect

Each case is a LIGGGHTS deck (liggghts/case_X.in) and the same scene in tetragel's scene format
(cases/case_X.json). The script runs both codes in a temporary directory, reads the final
per-sphere velocity and angular velocity, prints them side by side and exits with

    0  every component within tolerance,
    1  a mismatch (the table says which component and by how much),
    2  the check could not run (LIGGGHTS or the solver missing or failing, inconsistent files).

LIGGGHTS missing is a failure (exit 2), never a skip: a peer check that silently does not run
is worse than none.

Tolerance (see README.md): a velocity component passes if it is within 1% of the magnitude of
the pre-impact relative velocity |v_rel|, a spin component if within 1% of |v_rel| / r of that
sphere. The replica mode uses 1e-9 of the same scales: the replica performs LIGGGHTS's
arithmetic in the same order, so only round-off may differ.
"""

import argparse
import json
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.dont_write_bytecode = True  # ctest runs this from the source tree: leave no __pycache__
import liggghts_replica  # noqa: E402  (lives beside this script)

CASES = {
    "A": (HERE / "liggghts" / "case_A.in", HERE / "cases" / "case_A.json"),
    "B": (HERE / "liggghts" / "case_B.in", HERE / "cases" / "case_B.json"),
}
DEFAULT_LIGGGHTS = "/usr/bin/liggghts"
DUMP_NAME = "final.dump"  # written by the decks' final `run 0`
SOLVER_TOLERANCE = 0.01
REPLICA_TOLERANCE = 1e-9
LIGGGHTS_TIMEOUT_S = 120
SOLVER_TIMEOUT_S = 600


class PeerError(Exception):
    """The check could not be carried out (as opposed to: it ran and found a mismatch)."""


class FinalState:
    """Final per-sphere state, spheres in the scene's input order."""

    def __init__(self, position, velocity, angular_velocity, radius):
        self.position = np.asarray(position, dtype=float)
        self.velocity = np.asarray(velocity, dtype=float)
        self.angular_velocity = np.asarray(angular_velocity, dtype=float)
        self.radius = np.asarray(radius, dtype=float)


# --------------------------------------------------------------------------------------------
# LIGGGHTS side


def find_liggghts(requested):
    if requested:
        if not Path(requested).is_file():
            raise PeerError(f"LIGGGHTS not found at {requested} (given by --liggghts)")
        return Path(requested)
    if Path(DEFAULT_LIGGGHTS).is_file():
        return Path(DEFAULT_LIGGGHTS)
    found = shutil.which("liggghts")
    if found is None:
        raise PeerError(f"LIGGGHTS not found at {DEFAULT_LIGGGHTS} nor on PATH. The peer check "
                        "needs LIGGGHTS 3.8.0: on Debian `apt-get install liggghts`, or pass "
                        "--liggghts PATH.")
    return Path(found)


def read_last_dump_snapshot(path):
    """(timestep, {column: np.array}) of the last snapshot of a LIGGGHTS `dump custom` file,
    rows sorted by atom id."""
    lines = Path(path).read_text().splitlines()
    starts = [k for k, line in enumerate(lines) if line.startswith("ITEM: TIMESTEP")]
    if not starts:
        raise PeerError(f"{path}: no 'ITEM: TIMESTEP' in the dump")
    block = lines[starts[-1]:]
    timestep = int(block[1])
    atoms_at = next((k for k, line in enumerate(block) if line.startswith("ITEM: ATOMS")), None)
    if atoms_at is None:
        raise PeerError(f"{path}: last snapshot has no 'ITEM: ATOMS' section")
    columns = block[atoms_at].split()[2:]
    rows = []
    for line in block[atoms_at + 1:]:
        if line.startswith("ITEM:"):
            break
        if line.strip():
            rows.append([float(x) for x in line.split()])
    if not rows or any(len(r) != len(columns) for r in rows):
        raise PeerError(f"{path}: malformed ATOMS rows (expected {len(columns)} columns)")
    table = np.array(rows)
    table = table[np.argsort(table[:, columns.index("id")])]
    return timestep, {name: table[:, k] for k, name in enumerate(columns)}


def run_liggghts(exe, deck, workdir, scene):
    workdir.mkdir(parents=True, exist_ok=True)
    shutil.copy(deck, workdir / deck.name)
    log = workdir / "log.liggghts"
    cmd = [str(exe), "-in", deck.name, "-log", log.name, "-screen", "none", "-nocite"]
    try:
        proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True,
                              timeout=LIGGGHTS_TIMEOUT_S)
    except subprocess.TimeoutExpired as exc:
        raise PeerError(f"LIGGGHTS timed out after {LIGGGHTS_TIMEOUT_S} s on {deck}") from exc
    dump = workdir / DUMP_NAME
    if proc.returncode != 0 or not dump.is_file():
        tail = log.read_text().splitlines()[-25:] if log.is_file() else []
        raise PeerError(f"LIGGGHTS failed on {deck} (exit {proc.returncode}); "
                        f"stderr: {proc.stderr.strip()!r}; log tail:\n  " + "\n  ".join(tail))
    timestep, cols = read_last_dump_snapshot(dump)

    # The deck and the JSON are two descriptions of one scene; check what can be checked here
    # (liggghts_replica.py against LIGGGHTS checks the rest, e.g. dt and the contact laws).
    spheres = scene["spheres"]
    if timestep != int(scene["time"]["steps"]):
        raise PeerError(f"{deck}: final dump at step {timestep}, but the scene runs "
                        f"{scene['time']['steps']} steps")
    if len(cols["id"]) != len(spheres):
        raise PeerError(f"{deck}: {len(cols['id'])} atoms, the scene has {len(spheres)} spheres")
    density = {s["name"]: s["density"] for s in scene["species"]}
    for k, s in enumerate(spheres):
        mass = density[s["species"]] * 4.0 / 3.0 * math.pi * s["radius"] ** 3
        if (abs(cols["radius"][k] - s["radius"]) > 1e-12 * s["radius"]
                or abs(cols["mass"][k] - mass) > 1e-12 * mass):
            raise PeerError(f"{deck}: atom {k + 1} has radius {cols['radius'][k]}, mass "
                            f"{cols['mass'][k]}; the scene's sphere {k} has {s['radius']}, {mass}")
    return FinalState(np.column_stack([cols["x"], cols["y"], cols["z"]]),
                      np.column_stack([cols["vx"], cols["vy"], cols["vz"]]),
                      np.column_stack([cols["omegax"], cols["omegay"], cols["omegaz"]]),
                      cols["radius"])


# --------------------------------------------------------------------------------------------
# tetragel side


def run_solver(exe, scene_path, workdir, scene):
    import h5py  # only this mode needs it

    exe = Path(exe)
    if not exe.is_file():
        raise PeerError(f"tetragel-solver not found at {exe}")
    workdir.mkdir(parents=True, exist_ok=True)
    out = workdir / "result.h5"
    cmd = [str(exe), "run", "--config", str(scene_path), "--out", str(out)]
    try:
        proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True,
                              timeout=SOLVER_TIMEOUT_S)
    except subprocess.TimeoutExpired as exc:
        raise PeerError(f"tetragel-solver timed out after {SOLVER_TIMEOUT_S} s") from exc
    if proc.returncode != 0 or not out.is_file():
        raise PeerError(f"tetragel-solver failed (exit {proc.returncode}): {' '.join(cmd)}\n"
                        f"stdout: {proc.stdout.strip()[-2000:]}\n"
                        f"stderr: {proc.stderr.strip()[-2000:]}")
    with h5py.File(out, "r") as f:
        try:
            state = FinalState(f["/final/sphere_position"][()], f["/final/sphere_velocity"][()],
                               f["/final/sphere_angular_velocity"][()],
                               f["/final/sphere_radius"][()])
        except KeyError as exc:
            raise PeerError(f"{out}: missing dataset ({exc})") from exc
        resolved = f.attrs.get("config")
    n = len(scene["spheres"])
    if state.velocity.shape != (n, 3) or state.angular_velocity.shape != (n, 3):
        raise PeerError(f"{out}: /final/sphere_velocity has shape {state.velocity.shape}, "
                        f"expected ({n}, 3)")
    if resolved is not None:
        # The comparison only means something if both codes used the same dt and step count.
        if isinstance(resolved, bytes):
            resolved = resolved.decode()
        time = json.loads(resolved).get("time", {})
        for key in ("dt", "steps"):
            if key in time and not math.isclose(float(time[key]), float(scene["time"][key]),
                                                rel_tol=1e-12):
                raise PeerError(f"{out}: the solver resolved time/{key} = {time[key]}, the "
                                f"scene asks for {scene['time'][key]}")
    return state


def run_replica(scene, variant=frozenset()):
    replica = liggghts_replica.Replica(scene, variant).run()
    if replica.contacts_open_at_end():
        raise PeerError("the scene ends with a contact still closed: the rebound is not final "
                        "(run more steps)")
    state = FinalState(replica.x, replica.v, replica.omega, replica.radius)
    return state, replica


# --------------------------------------------------------------------------------------------
# comparison


def relative_speed_scale(scene):
    """Largest pre-impact relative speed: of two spheres, or of a sphere against a wall."""
    v = [np.array(s["velocity"], dtype=float) for s in scene["spheres"]]
    speeds = [np.linalg.norm(a - b) for k, a in enumerate(v) for b in v[k + 1:]]
    for w in scene.get("walls", []):
        vw = np.array(w.get("velocity", [0, 0, 0]), dtype=float)
        speeds += [np.linalg.norm(a - vw) for a in v]
    if not speeds or max(speeds) == 0.0:
        raise PeerError("the scene has no relative motion to scale the tolerance by")
    return max(speeds)


def compare(reference, candidate, scene, tolerance):
    """Rows (label, ref, cand, |diff|, allowed) and whether all are within tolerance."""
    v_scale = relative_speed_scale(scene)
    rows = []
    for k, s in enumerate(scene["spheres"]):
        for name, ref, cand, scale in (
                ("v", reference.velocity[k], candidate.velocity[k], v_scale),
                ("omega", reference.angular_velocity[k], candidate.angular_velocity[k],
                 v_scale / s["radius"])):
            for axis, a, b in zip("xyz", ref, cand):
                rows.append((f"sphere {k} {name}{axis}", a, b, abs(b - a), tolerance * scale))
    return rows, all(d <= allowed for *_, d, allowed in rows)


def worst_ratio(rows):
    return max(d / allowed for *_, d, allowed in rows)


def variant_ranking(scene, target, tolerance):
    """[(worst diff/allowed of `target` against the replica with one variant, variant)], best
    match first: which single departure from LIGGGHTS explains `target` best."""
    ranking = []
    for name in liggghts_replica.VARIANTS:
        state, _ = run_replica(scene, {name})
        rows, _ = compare(state, target, scene, tolerance)
        ranking.append((worst_ratio(rows), name))
    return sorted(ranking)


def print_table(title, rows, candidate_name, replica=None):
    print(title)
    header = f"  {'quantity':<18}{'LIGGGHTS':>16}{candidate_name:>16}"
    header += f"{'|diff|':>12}{'allowed':>12}{'diff/allowed':>14}"
    if replica is not None:
        header += f"{'replica':>16}"
    print(header)
    for n, (label, a, b, d, allowed) in enumerate(rows):
        line = f"  {label:<18}{a:>16.8e}{b:>16.8e}{d:>12.3e}{allowed:>12.3e}{d / allowed:>14.3g}"
        if replica is not None:
            line += f"{replica[n]:>16.8e}"
        print(line + ("" if d <= allowed else "   <-- MISMATCH"))


def flatten(state):
    return [x for k in range(len(state.radius))
            for x in list(state.velocity[k]) + list(state.angular_velocity[k])]


# --------------------------------------------------------------------------------------------
# closed-form sanity of the LIGGGHTS result (printed, for README.md and for a reader's trust)


def _cross(a, b):
    return np.cross(np.asarray(a, float), np.asarray(b, float))


def sanity_lines(scene, final, replica):
    species = {s["name"]: s for s in scene["species"]}
    sph = scene["spheres"]
    r = np.array([s["radius"] for s in sph])
    m = np.array([species[s["species"]]["density"] * 4 / 3 * math.pi * s["radius"] ** 3
                  for s in sph])
    inertia = 0.4 * m * r ** 2
    v0 = np.array([s["velocity"] for s in sph], float)
    w0 = np.array([s.get("angular_velocity", [0, 0, 0]) for s in sph], float)
    v1, w1 = final.velocity, final.angular_velocity
    out = []
    contacts = replica.all_contacts()
    for kind, key, c in contacts:
        out.append(f"  {kind} contact {key}: {c.steps} steps in contact "
                   f"(dt = 1/{c.steps} of the contact time), max overlap "
                   f"{100 * c.max_overlap_ratio:.3f}% of the (smaller) radius")
    if scene.get("walls") and len(sph) == 1:
        wall = scene["walls"][0]
        pair = next(p for p in scene["wall_pairs"] if p["species"] == sph[0]["species"])
        mu, mu_r = pair["friction"], pair["rolling_friction"]
        n = np.array(wall["normal"], float)
        n /= np.linalg.norm(n)
        vn0, vn1 = v0[0] @ n, v1[0] @ n
        out.append(f"  normal restitution v'_n/(-v_n) = {vn1 / -vn0:.4f} "
                   f"(input e = {pair['restitution']})")
        jn = m[0] * (vn1 - vn0)
        arm = -r[0] * n  # centre to contact point
        vt0 = v0[0] - vn0 * n
        slip0 = vt0 + _cross(w0[0], arm)
        slip0 -= (slip0 @ n) * n
        j_stick = 2.0 / 7.0 * m[0] * np.linalg.norm(slip0)
        j_slide = mu * jn
        out.append(f"  contact-point slip before: {np.array2string(slip0, precision=5)} m/s; "
                   f"impulse to stop it (2/7) m|u| = {j_stick:.4e} N s, Coulomb cap mu*J_n = "
                   f"{j_slide:.4e} N s -> {'sticks (rolls)' if j_stick < j_slide else 'slides'}")
        jt = -min(j_stick, j_slide) * slip0 / np.linalg.norm(slip0)
        v_pred = v0[0] + jt / m[0] + (vn1 - vn0) * n
        w_pred = w0[0] + _cross(arm, jt) / inertia[0]
        out.append(f"  rigid-body estimate (no rolling resistance, no tangential compliance): "
                   f"v' = {np.array2string(v_pred, precision=5)}, "
                   f"omega' = {np.array2string(w_pred, precision=4)}")
        out.append(f"  LIGGGHTS:                                                            "
                   f"v' = {np.array2string(v1[0], precision=5)}, "
                   f"omega' = {np.array2string(w1[0], precision=4)}")
        slip1 = v1[0] - vn1 * n + _cross(w1[0], arm)
        slip1 -= (slip1 @ n) * n
        out.append(f"  contact-point slip after: {np.array2string(slip1, precision=5)} m/s, "
                   f"u'.u/|u|^2 = {slip1 @ slip0 / (slip0 @ slip0):.4f}")
        # About the contact point the contact force has no moment (up to the lever arm r-delta/2
        # vs r), so this angular momentum changes only by the rolling-resistance impulse, which
        # epsd2 bounds by mu_r R J_n.
        lc0 = inertia[0] * w0[0] + m[0] * _cross(-arm, v0[0])
        lc1 = inertia[0] * w1[0] + m[0] * _cross(-arm, v1[0])
        dl = lc1 - lc0
        dl_t = dl - (dl @ n) * n
        out.append(f"  angular momentum about the contact point, tangential change "
                   f"{np.linalg.norm(dl_t):.4e} N m s <= rolling bound mu_r R J_n = "
                   f"{mu_r * r[0] * jn:.4e} N m s")
        out.append(f"  torsion (spin about the normal): {w0[0] @ n:.6g} -> {w1[0] @ n:.6g} rad/s "
                   "(epsd2 drops torsion and Hertz-Mindlin has no twisting torque)")
    elif len(sph) == 2 and not scene.get("walls"):
        pair = next(p for p in scene["pairs"]
                    if sorted(p["species"]) == sorted([sph[0]["species"], sph[1]["species"]]))
        mu = pair["friction"]
        p0, p1 = (m[:, None] * v0).sum(0), (m[:, None] * v1).sum(0)
        m_eff = m[0] * m[1] / (m[0] + m[1])
        vrel0 = v0[0] - v0[1]
        scale_p = m_eff * np.linalg.norm(vrel0)
        x0 = np.array([s["position"] for s in sph], float)
        l0 = sum(_cross(x0[k], m[k] * v0[k]) + inertia[k] * w0[k] for k in range(2))
        l1 = sum(_cross(final.position[k], m[k] * v1[k]) + inertia[k] * w1[k] for k in range(2))
        out.append(f"  linear momentum change |dP| / (m* |v_rel|) = "
                   f"{np.linalg.norm(p1 - p0) / scale_p:.2e}")
        out.append(f"  angular momentum change (about the origin) |dL| / (m* |v_rel| (r1+r2)) = "
                   f"{np.linalg.norm(l1 - l0) / (scale_p * r.sum()):.2e}")
        _, _, c = next(x for x in contacts if x[0] == "pair")
        en0, en1 = c.first_normal, c.last_normal  # from sphere 1 to sphere 0
        vrel1 = v1[0] - v1[1]
        vn0, vn1 = vrel0 @ en0, vrel1 @ en1
        out.append(f"  normal restitution (normals at first and last contact step) = "
                   f"{vn1 / -vn0:.4f} (input e = {pair['restitution']})")
        slip0 = vrel0 - vn0 * en0 + _cross(en0, r[0] * w0[0] + r[1] * w0[1])
        jn = m_eff * (vn1 - vn0)
        j_stick = 2.0 / 7.0 * m_eff * np.linalg.norm(slip0)
        jt_meas = m[0] * (v1[0] - v0[0])
        jt_meas -= (jt_meas @ en0) * en0
        out.append(f"  contact-point slip before: |u| = {np.linalg.norm(slip0):.5f} m/s; "
                   f"impulse to stop it (2/7) m*|u| = {j_stick:.4e} N s, Coulomb cap mu*J_n = "
                   f"{mu * jn:.4e} N s -> {'sticks' if j_stick < mu * jn else 'slides'}; "
                   f"LIGGGHTS tangential impulse ~ {np.linalg.norm(jt_meas):.4e} N s")
        slip1 = vrel1 - vn1 * en1 + _cross(en1, r[0] * w1[0] + r[1] * w1[1])
        out.append(f"  contact-point slip after: |u'| = {np.linalg.norm(slip1):.5f} m/s, "
                   f"u'.u/|u|^2 = {slip1 @ slip0 / (slip0 @ slip0):.4f} (negative: the "
                   "tangential spring recoils, which a rigid-body estimate cannot show)")
    return out


# --------------------------------------------------------------------------------------------


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", choices=sorted(CASES), help="a bundled case (deck + scene)")
    ap.add_argument("--deck", type=Path, help="LIGGGHTS input deck (overrides --case)")
    ap.add_argument("--scene", type=Path, help="tetragel scene JSON (overrides --case)")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--solver", help="path to tetragel-solver: compare it against LIGGGHTS")
    mode.add_argument("--replica", action="store_true",
                      help="compare liggghts_replica.py against LIGGGHTS (checks the documented "
                      "conventions and that deck and scene describe the same scene)")
    mode.add_argument("--sensitivity", action="store_true",
                      help="print how far each convention variant of the replica lands from "
                      "LIGGGHTS, in units of the solver tolerance (what this check can detect)")
    ap.add_argument("--variant", action="append", default=[],
                    choices=sorted(liggghts_replica.VARIANTS),
                    help="with --replica: depart from LIGGGHTS in this way (repeatable); used to "
                    "show that the check catches a convention change")
    ap.add_argument("--diagnose", action="store_true",
                    help="with --solver: rank the replica variants against the solver even if "
                    "the check passes")
    ap.add_argument("--liggghts", help=f"LIGGGHTS executable (default {DEFAULT_LIGGGHTS})")
    ap.add_argument("--tolerance", type=float,
                    help=f"fraction of the scales (default {SOLVER_TOLERANCE} with --solver, "
                    f"{REPLICA_TOLERANCE} with --replica)")
    ap.add_argument("--keep", action="store_true", help="keep the working directory")
    args = ap.parse_args(argv)

    deck = args.deck or (CASES[args.case][0] if args.case else None)
    scene_path = args.scene or (CASES[args.case][1] if args.case else None)
    if deck is None or scene_path is None:
        ap.error("give --case, or both --deck and --scene")
    if args.variant and not args.replica:
        ap.error("--variant only applies to --replica")
    tolerance = args.tolerance
    if tolerance is None:
        tolerance = REPLICA_TOLERANCE if args.replica else SOLVER_TOLERANCE

    workdir = Path(tempfile.mkdtemp(prefix="tetragel-peer-"))
    try:
        try:
            scene = json.loads(Path(scene_path).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise PeerError(f"cannot read scene {scene_path}: {exc}") from exc
        exe = find_liggghts(args.liggghts)
        ref = run_liggghts(exe, Path(deck), workdir / "liggghts", scene)
        rep_state, replica = run_replica(scene)
        if args.sensitivity:
            print(f"sensitivity of {deck.name}: worst |variant - LIGGGHTS| / allowed at "
                  f"tolerance {tolerance:g} (> 1 means the peer check would flag it)")
            for ratio, name in sorted(variant_ranking(scene, ref, tolerance), reverse=True):
                print(f"  {ratio:10.3g}  {name:<24} {liggghts_replica.VARIANTS[name]}")
            return 0
        if args.replica:
            cand, cand_name = rep_state, "replica"
            if args.variant:
                cand, _ = run_replica(scene, set(args.variant))
                cand_name = "variant"
                print(f"replica variant: {', '.join(args.variant)}")
            replica_column = None
        else:
            cand, cand_name = run_solver(args.solver, Path(scene_path).resolve(),
                                         workdir / "tetragel", scene), "tetragel"
            replica_column = flatten(rep_state)
        rows, ok = compare(ref, cand, scene, tolerance)
        if args.replica:
            # The replica is meant to be LIGGGHTS's arithmetic: positions must agree too.
            length = relative_speed_scale(scene) * scene["time"]["dt"] * scene["time"]["steps"]
            for k in range(len(scene["spheres"])):
                for axis, a, b in zip("xyz", ref.position[k], cand.position[k]):
                    rows.append((f"sphere {k} {axis}", a, b, abs(b - a), tolerance * length))
            ok = all(d <= allowed for *_, d, allowed in rows)
        title = (f"peer check {deck.name} / {Path(scene_path).name}: {cand_name} vs LIGGGHTS "
                 f"({exe}), tolerance {tolerance:g} of |v_rel| = "
                 f"{relative_speed_scale(scene):.6g} m/s (spin: of |v_rel|/r)")
        print_table(title, rows, cand_name, replica_column)
        print("sanity of the LIGGGHTS result:")
        print("\n".join(sanity_lines(scene, ref, replica)))
        if args.keep:
            print(f"working directory kept: {workdir}")
        if (args.diagnose or not ok) and not args.replica:
            print("diagnosis: single departures from LIGGGHTS ranked by how well they reproduce "
                  f"the {cand_name} result (worst diff/allowed; < 1 would explain it):")
            base = worst_ratio(compare(rep_state, cand, scene, tolerance)[0])
            print(f"  {base:10.3g}  (none: LIGGGHTS conventions)")
            for ratio, name in variant_ranking(scene, cand, tolerance)[:5]:
                print(f"  {ratio:10.3g}  {name:<24} {liggghts_replica.VARIANTS[name]}")
        print("PASS" if ok else "FAIL: components outside tolerance are marked above")
        return 0 if ok else 1
    except PeerError as exc:
        print(f"ERROR: {exc}", file=sys.stderr)
        if any(workdir.iterdir()):  # something ran: keep its logs for the reader
            print(f"working directory kept: {workdir}", file=sys.stderr)
            args.keep = True
        return 2
    finally:
        if not args.keep:
            shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
