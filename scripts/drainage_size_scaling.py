#!/usr/bin/python3
"""Fits the holds of scripts/drainage-size-scaling.sh's runs and tests t ~ d^2 (a reference check).

For each result file RATIO-K-SEED.h5: the hold (phase 3) fitted as F_inf + A exp(-t/T) (T on a
fine log grid, F_inf and A by least squares), t_half (the time to half the hold's drop) and the
relaxed fraction 1 - F(end)/F(start); with the Biot pore fluid, also the half-time of the mean
|p| over the hold (p_half). Prints the per-run table, then per (K, ratio) the means and
the size ratios of T and t_half against (d2/d1)^2 (drainage) and 1 (a size-independent time).
"""
import json
import math
import pathlib
import sys

import h5py
import numpy as np


def hold_fit(t, f):
    t = t - t[0]
    best = (math.inf, 0.0, 0.0)
    for T in np.geomspace(1e-2 * t[-1], 10 * t[-1], 600):
        x = np.exp(-t / T)
        a = np.vstack([np.ones_like(x), x]).T
        coef, *_ = np.linalg.lstsq(a, f, rcond=None)
        r = float(np.sum((a @ coef - f) ** 2))
        if r < best[0]:
            best = (r, T, coef[1] / coef[0] if coef[0] != 0 else math.nan)
    target = f[0] - 0.5 * (f[0] - f[-1])
    half = next((t[k] for k in range(len(f)) if f[k] <= target), t[-1])
    return best[1], best[2], half


def main(out):
    rows = []
    for h5 in sorted(pathlib.Path(out).glob("*.h5")):
        ratio, k, seed = h5.stem.split("-", 2)[0], None, None
        parts = h5.stem.split("-")
        ratio, seed = parts[0], parts[-1]
        k = "-".join(parts[1:-1])
        with h5py.File(h5) as f:
            s = f["series"]
            phase = s["phase"][()]
            t = s["time"][()][phase == 3]
            force = s["force"][()][phase == 3]
            derived = json.loads(f.attrs["derived"])
            # The Biot pore fluid's mean |p| over the hold (drainage model "biot").
            abs_p = s["pore_pressure_abs_mean"][()][phase == 3] \
                if "pore_pressure_abs_mean" in s else None
            mean_p = s["pore_pressure_mean"][()][phase == 3] \
                if "pore_pressure_mean" in s else None
            drained = s["pore_fluid_drained_volume"][()][phase == 3] \
                if "pore_fluid_drained_volume" in s else None
        if len(t) < 20:
            print(f"{h5.name}: no hold (ended early?)")
            continue
        T, frac, half = hold_fit(t, force)
        p_half = math.nan
        if abs_p is not None and abs_p[0] > 0.0:
            k_half = next((k for k in range(len(abs_p)) if abs_p[k] <= 0.5 * abs_p[0]), None)
            p_half = t[k_half] - t[0] if k_half is not None else math.nan
        # The bulk pore pressure (signed mean: the suction of a dilatant assembly) relaxes by
        # the fluid's flow through the surface: its time T_p of F_inf + A exp(-t/T) fitted to it,
        # and the fluid volume that crossed the surface over the hold.
        T_p = hold_fit(t, mean_p)[0] if mean_p is not None else math.nan
        flow = abs(drained[-1] - drained[0]) if drained is not None else math.nan
        rows.append({"ratio": float(ratio), "k": k, "seed": int(seed), "T": T, "A/Finf": frac,
                     "t_half": half, "F0": force[0], "kept": force[-1] / force[0],
                     "p_half": p_half, "p0": abs_p[0] if abs_p is not None else math.nan,
                     "T_p": T_p, "flow": flow,
                     "pm0": mean_p[0] if mean_p is not None else math.nan,
                     "x": derived.get("drag_step_number", 0.0),
                     "iterations": derived.get("drag_solve_iterations", {}).get("mean", 0.0)})
        # The solver's time-scale check (docs/mechanisms.md section 3), when the file has it:
        # the bead's wave time and the drainage's Biot half-time estimate.
        check = derived.get("time_scale_check", {})
        rows[-1]["wave"] = check.get("wave_time_s", math.nan)
        rows[-1]["estimate"] = check.get("half_times", {}).get("drainage", {}).get(
            "half_time_simulated_s", math.nan)
    print("| ratio | k [m^2] | seed | F(t0) [N] | F(end)/F(t0) | T [ms] | t_half [ms] | Biot t_half "
          "estimate [ms] | wave time [ms] | t_half / wave time | drag x | CG its | mean abs(p) at t0 "
          "[Pa] | its t_half [ms] | mean p at t0 [Pa] | its T_p [ms] | fluid through the surface "
          "[m^3] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['ratio']} | {r['k']} | {r['seed']} | {r['F0']:.4g} | {r['kept']:.3f} | "
              f"{1e3 * r['T']:.3g} | {1e3 * r['t_half']:.3g} | {1e3 * r['estimate']:.3g} | "
              f"{1e3 * r['wave']:.3g} | {r['t_half'] / r['wave']:.3g} | {r['x']:.3g} | "
              f"{r['iterations']:.3g} | {r['p0']:.4g} | {1e3 * r['p_half']:.3g} | "
              f"{r['pm0']:.4g} | {1e3 * r['T_p']:.3g} | {r['flow']:.3g} |")
    print()
    print("| k [m^2] | ratio | runs | F(end)/F(t0) | t_half [ms] mean +- se | T [ms] mean +- se |")
    print("|---|---|---|---|---|---|")
    groups = {}
    for r in rows:
        groups.setdefault((r["k"], r["ratio"]), []).append(r)
    def ms(v):
        v = np.array(v)
        se = v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else math.nan
        return v.mean(), se
    for (k, ratio), g in sorted(groups.items()):
        kept = ms([r["kept"] for r in g])
        th = ms([1e3 * r["t_half"] for r in g])
        T = ms([1e3 * r["T"] for r in g])
        print(f"| {k} | {ratio} | {len(g)} | {kept[0]:.3f} +- {kept[1]:.3f} | "
              f"{th[0]:.3g} +- {th[1]:.2g} | {T[0]:.3g} +- {T[1]:.2g} |")
    print()
    ratios = sorted({r["ratio"] for r in rows})
    if len(ratios) == 2:
        expected = (ratios[1] / ratios[0]) ** 2
        for k in sorted({r["k"] for r in rows}):
            a = [r for r in rows if r["k"] == k and r["ratio"] == ratios[0]]
            b = [r for r in rows if r["k"] == k and r["ratio"] == ratios[1]]
            if not a or not b:
                continue
            for name in ("t_half", "T", "p_half", "T_p"):
                la = np.log([r[name] for r in a])
                lb = np.log([r[name] for r in b])
                if not (np.all(np.isfinite(la)) and np.all(np.isfinite(lb))):
                    continue
                diff = lb.mean() - la.mean()
                se = math.sqrt(la.var(ddof=1) / len(la) + lb.var(ddof=1) / len(lb)) \
                    if len(la) > 1 and len(lb) > 1 else math.nan
                print(f"k = {k}: {name}({ratios[1]}) / {name}({ratios[0]}) = {math.exp(diff):.3g} "
                      f"(ln {diff:+.3f} +- {se:.3f}); d^2 predicts {expected:.3g} "
                      f"(ln {math.log(expected):+.3f}), a size-independent time 1")
    # Darcy: the time as 1 / k, per size, between each pair of permeabilities.
    perms = sorted({r["k"] for r in rows if r["k"] != "none"}, key=float)
    for ratio in ratios:
        for lo, hi in zip(perms, perms[1:]):
            for name in ("t_half", "p_half", "T_p", "flow"):
                a = [r[name] for r in rows if r["k"] == lo and r["ratio"] == ratio]
                b = [r[name] for r in rows if r["k"] == hi and r["ratio"] == ratio]
                if not a or not b or not np.all(np.isfinite(a + b)):
                    continue
                la, lb = np.log(a), np.log(b)
                diff = la.mean() - lb.mean()
                se = math.sqrt(la.var(ddof=1) / len(la) + lb.var(ddof=1) / len(lb)) \
                    if len(la) > 1 and len(lb) > 1 else math.nan
                law = float(hi) / float(lo)
                if name == "flow":  # early-time diffusion: the volume grows as sqrt(k t)
                    law = 1.0 / math.sqrt(law)
                print(f"ratio {ratio}: {name}(k = {lo}) / {name}(k = {hi}) = "
                      f"{math.exp(diff):.3g} (ln {diff:+.3f} +- {se:.3f}); Darcy predicts "
                      f"{law:.3g}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/drainage-size-scaling")
