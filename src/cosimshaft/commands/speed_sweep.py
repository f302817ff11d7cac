"""``cosimshaft speed-sweep [SCENARIO] [--rpm 1300:1650:5] [--orders 12] [--band 0.10]
[--json] [--out DIR]``: the forced response of the linearised train over a speed range —
the steady crank-end torque per order and its dynamic peak at each speed, with the
torsional resonances and the API 618 band; writes speed_sweep.csv, speed_sweep.png and
speed_sweep.json.

The train is the scenario's (TOML/SSP or embedded name; default: the embedded default)
with ideal crosshead pins and its films' linear law, linearised along the rigid rotation
at each speed (Hill's method on the crank train's own Jacobian: the reciprocating masses'
variable inertia and the gas stiffness kept); the gas forces are its indicator cycle.
"""
from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import numpy as np

from cosimshaft.commands import MACHINE_HELP, error, plain_help


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "speed-sweep", help="forced response of the linearised train over a speed range (per order, API 618 band)",
        description=plain_help(__doc__.split("\n\n", 1)[1]))
    p.add_argument("scenario", nargs="?", help="scenario .toml/.ssp or embedded name (default: default)")
    p.add_argument("--machine", help=MACHINE_HELP)
    p.add_argument("--rpm", default="1300:1650:5", help="speeds FIRST:LAST:STEP [rpm] (default 1300:1650:5)")
    p.add_argument("--orders", type=int, default=12, help="orders of running speed reported (default 12, at most 14)")
    p.add_argument("--band", type=float, default=0.10, help="API 618 band half-width, fraction (default 0.10)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the text summary")
    p.add_argument("--out", default="out", help="folder for the CSV, PNG and JSON (default out)")
    p.set_defaults(fn=run)


_err = partial(error, command="speed-sweep")


def parse_rpm(text: str) -> np.ndarray:
    """``FIRST:LAST:STEP`` → the speeds, LAST included when the step lands on it."""
    try:
        first, last, step = (float(v) for v in text.split(":"))
    except ValueError:
        raise ValueError(f"--rpm {text!r}: give FIRST:LAST:STEP in rpm, e.g. 1300:1650:5") from None
    if not (0 < first < last and step > 0) or (last - first) / step > 10_000:
        raise ValueError(f"--rpm {text!r}: need 0 < FIRST < LAST and 0 < STEP (at most 10 000 speeds)")
    return np.arange(first, last + 0.5 * step, step)


def run(a) -> int:
    from tqdm import tqdm

    from cosimshaft.analysis import speed_sweep as ss
    from cosimshaft.cosim.scenarios import load_system

    if not 0.0 < a.band < 1.0:
        return _err(f"--band {a.band:g}: must lie between 0 and 1")
    try:
        rpms = parse_rpm(a.rpm)
        system = load_system(a.scenario, a.machine)
        with tqdm(total=len(rpms), desc="speed-sweep", unit="speed", disable=a.json) as bar:
            sw = ss.speed_sweep(system, rpms, a.orders, progress=lambda r: bar.update(1))
    except (ValueError, ss.SweepError) as exc:
        return _err(exc)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    sw.to_csv(out / "speed_sweep.csv")
    png = ss.plot_sweep(sw, out / "speed_sweep.png", f"Forced response over the speed range, {system.name}", a.band)
    i_peak = int(np.argmax(sw.total))
    rep = {"scenario": system.name, "rated_rpm": sw.rated_rpm, "rpm": [float(r) for r in sw.rpm],
           "orders": sw.orders.tolist(), "dynamic_peak": sw.total.tolist(), "mean": sw.mean.tolist(),
           "torsional_modes_hz": sw.modes_hz, "crossings": sw.crossings(a.band), "notes": sw.notes,
           "fillet_shear_orders_pa": sw.fillet_orders.tolist(), "fillet_shear_peak_pa": sw.fillet_total.tolist(),
           "largest": {"rpm": float(sw.rpm[i_peak]), "dynamic_peak": float(sw.total[i_peak]),
                       "fillet_shear_peak_pa": float(sw.fillet_total[i_peak])},
           "csv": str(out / "speed_sweep.csv"), "png": str(png)}
    (out / "speed_sweep.json").write_text(json.dumps(rep, indent=1), encoding="utf-8")
    if a.json:
        print(json.dumps(rep, indent=1))
        return 0
    print(f"speed-sweep {system.name}: {len(sw.rpm)} speeds {sw.rpm[0]:g}…{sw.rpm[-1]:g} rpm, "
          f"crank-end torque of the linearised train (ideal pins)")
    for n in sw.notes:
        print(f"  note: {n}")
    print(f"  largest dynamic peak {sw.total[i_peak]:.0f} N·m at {sw.rpm[i_peak]:g} rpm "
          f"({sw.fillet_total[i_peak] / 1e6:.1f} MPa torsional shear at the coupling-side journal fillet); "
          f"at {sw.rated_rpm:g} rpm: {np.interp(sw.rated_rpm, sw.rpm, sw.total):.0f} N·m")
    for c in sw.crossings(a.band):
        print(f"  resonance {c['mode_hz']:.1f} Hz × order {c['order']} at {c['rpm']:.0f} rpm"
              f"{'  (inside the API 618 band)' if c['in_band'] else ''}")
    print(f"  wrote {out / 'speed_sweep.csv'}, {png}, {out / 'speed_sweep.json'}")
    return 0
