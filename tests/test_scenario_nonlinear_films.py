"""The nonlinear-film MC scenario against the linear one (same machine, 1 s)."""
from cosimshaft.analysis.case import case_metrics
from cosimshaft.cli import load_system
from cosimshaft.cosim.master import Master


def test_nonlinear_films_keep_the_journals_off_the_bush(fmu_dir):
    """The linear film (K, C about the 1344 N static equilibrium) lets the ≈ 40 kN throw
    loads push the journals beyond the 0.1 mm clearance (measured 38 µm of rub in 1 s);
    the finite-difference film force grows without bound as ε → 1 (the Reynolds solution),
    so with it the journals stay inside (measured: no rub). Torsion is untouched by it:
    the peak crank-end torque stays within 1 %."""
    runs = {}
    for name in ("mc", "mc-nl"):
        s = load_system(name)
        runs[name] = case_metrics(Master(s, fmu_dir, progress=False).run(), s)
    lin, nl = runs["mc"], runs["mc-nl"]
    assert lin["max_rub"] > 10e-6, lin["max_rub"]
    assert nl["max_rub"] < 0.1 * lin["max_rub"], (nl["max_rub"], lin["max_rub"])
    assert abs(nl["peak_T_crank_end"] / lin["peak_T_crank_end"] - 1) < 0.01
    assert load_system("mc-nl").components["bearing3"].parameters["mode"] == "nonlinear"
