"""The speed sweep (analysis.speed_sweep: the linearised train's steady response at each
speed) against the time-domain co-simulation of the ideal-joint train (scenario ideal:
ideal pins, rigid journals, the indicator gas cycle) at three speeds, per order; and the
command's files and its one-line refusals."""
import json
import math

import numpy as np
import pytest

from cosimshaft.analysis import speed_sweep as ss
from cosimshaft.analysis.metrics import order_phasors
from cosimshaft.cli import main
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system

SPEEDS = (1400.0, 1486.0, 1580.0)


def cosimulated_orders(fmu_dir, rpm, k_max=10):
    s = load_system("ideal")
    s.set("motor.rpm_set", rpm)
    s.set("crank.omega0", rpm * math.pi / 30.0)
    r = Master(s, fmu_dir, progress=False).run()
    o, Y = order_phasors(r.time, r["crank.T_crank_end"], rpm / 60.0, 10)
    return np.abs(Y[[int(np.argmin(np.abs(o - k))) for k in range(1, k_max + 1)]])


@pytest.mark.parametrize("rpm", SPEEDS)
def test_sweep_orders_equal_the_cosimulation(fmu_dir, rpm):
    """Orders 1–10 above 2 % of the largest within 5 % of the co-simulation's last 10
    revolutions (measured at 1486 rpm: ≤ 0.8 %)."""
    sim = cosimulated_orders(fmu_dir, rpm)
    sw = ss.speed_sweep(load_system("ideal"), [rpm], max_order=10)
    sel = sim >= 0.02 * sim.max()
    assert sel.sum() >= 7
    np.testing.assert_allclose(sw.orders[0][sel], sim[sel], rtol=0.05)


def test_speed_sweep_command_writes_its_files(tmp_path, capsys):
    assert main(["speed-sweep", "ideal", "--rpm", "1300:1650:50", "--json", "--out", str(tmp_path)]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["rpm"] == [1300.0 + 50 * k for k in range(8)]
    assert len(rep["orders"]) == 8 and len(rep["orders"][0]) == 12
    # the 135 Hz mode meets 6× at 1351 rpm: the dynamic peak there exceeds the rated one
    assert any(c["order"] == 6 and abs(c["rpm"] - 1351) < 2 for c in rep["crossings"])
    rows = np.loadtxt(tmp_path / "speed_sweep.csv", delimiter=",", skiprows=1)
    assert rows.shape == (8, 15 + 13)
    # the fillet columns: the torque through the coupling-side journal as its shear stress
    from cosimshaft.analysis.stress import FilletGeometry, shaft_stresses
    tau = shaft_stresses(rows[:, 3:15], 0.0, FilletGeometry.default().d_journal)[0] / 1e6
    np.testing.assert_allclose(rows[:, 16:28], tau, rtol=1e-5)
    assert np.allclose(rep["fillet_shear_peak_pa"], rows[:, 15] * 1e6, rtol=1e-5)
    assert (tmp_path / "speed_sweep.png").stat().st_size > 10_000


def test_speed_sweep_refuses_bad_input_in_one_line(tmp_path, capsys):
    assert main(["speed-sweep", "ideal", "--rpm", "1650:1300:5", "--out", str(tmp_path)]) == 2
    assert "FIRST < LAST" in capsys.readouterr().err
    assert main(["speed-sweep", "ideal", "--rpm", "fast", "--out", str(tmp_path)]) == 2
    assert "FIRST:LAST:STEP" in capsys.readouterr().err
    assert main(["speed-sweep", "ideal", "--orders", "40", "--out", str(tmp_path)]) == 2
    assert "orders 40" in capsys.readouterr().err
