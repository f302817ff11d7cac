"""``cosimshaft campbell [SCENARIO | --frequencies LIST] --rpm 1486 [--band 0.10]
[--orders 10] [--json] [--out DIR]``: natural frequencies with labels, resonance table,
API 618 verdicts and a Campbell diagram PNG.

With a scenario (TOML/SSP or embedded name; default: the embedded default) the modes come
from a linear train with the scenario's crank, bearing and motor parameters: ``--model
body`` the spinning FE body the ``fe`` crank train integrates, linearised at the running
speed (:mod:`cosimshaft.physics.body_modal`: gyroscopic and centrifugal terms, films in the
body frame), ``--model train`` the beam FE train of :mod:`cosimshaft.physics.modal`
(default: body for ``shaft_model = "fe"``, else train); ``--case`` picks CPC/SBC/MC/rigid
(default: SBC for film journals, rigid for rigid ones). With ``--frequencies f1:label,f2:label,…`` (Hz) the
given frequencies are checked (e.g. another tool's results, or the paper's Table 4).
"""
from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import numpy as np

from cosimshaft.commands import MACHINE_HELP, error, plain_help

N_SWEEP = 50


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "campbell", help="natural frequencies, resonance table, API 618 check and Campbell diagram",
        description=plain_help(__doc__.split("\n\n", 1)[1]))
    p.add_argument("scenario", nargs="?", help="scenario .toml/.ssp or embedded name (default: default)")
    p.add_argument("--machine", help=MACHINE_HELP)
    p.add_argument("--frequencies", help="check these frequencies instead: f1:label,f2:label,… (Hz)")
    p.add_argument("--rpm", type=float, default=None,
                   help="running speed [rpm] (default: the scenario motor's rpm_set, else 1486)")
    p.add_argument("--band", type=float, default=0.10, help="speed band half-width, fraction (default 0.10)")
    p.add_argument("--orders", type=int, default=10, help="highest order of running speed (default 10)")
    p.add_argument("--case", choices=("auto", "CPC", "SBC", "MC", "rigid"), default="auto",
                   help="support/pin case of the modal analysis (default auto: from the scenario)")
    p.add_argument("--model", choices=("auto", "body", "train"), default="auto",
                   help="linear train: body = the spinning FE body the fe crank train integrates, train = the "
                        "beam FE train (default auto: body for shaft_model fe, else train)")
    p.add_argument("--modes", type=int, default=10, help="number of modes (default 10)")
    p.add_argument("--prestress", action="store_true", help="add the geometric stiffness of the mean torque")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the text report")
    p.add_argument("--out", default="out", help="folder for campbell.png (default out)")
    p.set_defaults(fn=run)


_err = partial(error, command="campbell")


def run(a) -> int:
    from cosimshaft.analysis import campbell as cp
    from cosimshaft.physics import body_modal, modal
    from cosimshaft.physics import craig_bampton as cbm
    from cosimshaft.physics import crankshaft_fe as fe

    if a.frequencies is not None and a.scenario is not None:
        return _err("give either a SCENARIO or --frequencies, not both")
    if a.modes < 1:
        return _err(f"--modes {a.modes}: must be >= 1")
    try:
        if a.frequencies is not None:
            rpm = 1486.0 if a.rpm is None else a.rpm
            modes = [(f, lab, None) for f, lab in cp.parse_frequencies(a.frequencies)]
            extra = {"source": "--frequencies"}
            sweep = None
            title = "Campbell diagram (given frequencies)"
        else:
            from cosimshaft.cosim.scenarios import load_system
            system = load_system(a.scenario, a.machine)
            spec, rpm_s = modal.spec_from_system(system)
            spec.prestress = a.prestress
            rpm = rpm_s if a.rpm is None else a.rpm
            cp._check_args(rpm, a.band, a.orders)
            case = modal.default_case(system) if a.case == "auto" else a.case
            b = body_modal.builder_for(spec, a.model)
            model = "body" if isinstance(b, body_modal.BodyTrainBuilder) else "train"
            if model == "body" and a.prestress:
                return _err("--prestress: only with --model train (the body has no geometric stiffness)")
            tr = b.train(case, rpm)
            und = modal.undamped_modes(tr, a.modes)
            dam = modal.damped_modes(tr, a.modes)
            modes = [(m.f_hz, m.label, {"fractions": {k: round(v, 4) for k, v in m.fractions.items()}})
                     for m in und]
            rpms = np.linspace(0.25 * rpm, 2.0 * rpm, N_SWEEP)
            F, _ = modal.campbell_sweep(rpms, case, a.modes, builder=b)
            sweep = (rpms, F)
            extra = {"source": str(system.source or system.name), "case": case, "model": model,
                     "prestress": a.prestress,
                     "damped_modes": [m.as_dict() for m in dam]}
            title = f"Campbell diagram, {system.name}, case {case}" + (", spinning FE body" if model == "body" else "")
        cp._check_args(rpm, a.band, a.orders)
        rep = cp.report(modes, rpm, a.band, a.orders, extra)
        png = cp.plot_campbell(Path(a.out) / "campbell.png", rpm, a.band, a.orders,
                               [(f, lab) for f, lab, _ in modes], sweep, title)
        rep["png"] = str(png)
    except (cp.CampbellInputError, modal.ModalError, fe.GeometryError, cbm.ReductionError) as exc:
        return _err(exc)
    if a.json:
        print(json.dumps(rep, indent=1))
    else:
        print(cp.format_text(rep))
    return 0
