"""Several instances of one FMU in one process stay independent: two crank trains with
different pin clearances and five bearings with different loads, stepped together, give
bit-identical results to each instance run on its own (reference: the solo runs)."""
import numpy as np

from cosimshaft.cosim.master import Master
from cosimshaft.cosim.system import System


def _system(cranks, bearings=()):
    s = System(name="many")
    s.experiment.stop_time, s.experiment.step_size = 0.01, 1e-4
    s.add("motor", "MotorDrive", mode="prescribed")
    for name, clearance in cranks:
        s.add(name, "CrankTrain", journal_support="rigid", **{f"clearance_{i}": clearance for i in range(1, 5)})
        s.connect("motor.phi", f"{name}.phi_motor")
        s.connect("motor.omega", f"{name}.omega_motor")
    s.connect(f"{cranks[0][0]}.T_motor_end", "motor.T_load")
    for name, load in bearings:
        s.add(name, "OilFilmBearing", mode="linear", W_static=load)
        s.connect(f"{cranks[0][0]}.omegaj_1", f"{name}.omega")
    return s


def test_two_crank_trains_and_five_bearings_are_independent(fmu_dir):
    cranks = [("ctA", 0.0), ("ctB", 1e-4)]
    bearings = [(f"b{k}", 800.0 + 300.0 * k) for k in range(5)]
    together = Master(_system(cranks, bearings), fmu_dir, progress=False).run()
    solo_a = Master(_system(cranks[:1], bearings[:1]), fmu_dir, progress=False).run()
    # ctB alone must still be driven by the same motor: the motor is prescribed, so its
    # feedback torque (from the first crank) does not change its motion
    solo_b = Master(_system(cranks[1:], bearings[4:]), fmu_dir, progress=False).run()
    for name in ("T_motor_end", "T_crank_end", "a_2", "pen_3"):
        np.testing.assert_array_equal(together[f"ctA.{name}"], solo_a[f"ctA.{name}"])
        np.testing.assert_array_equal(together[f"ctB.{name}"], solo_b[f"ctB.{name}"])
    assert np.max(np.abs(together["ctA.T_crank_end"] - together["ctB.T_crank_end"])) > 1.0
    np.testing.assert_array_equal(together["b0.Kxx"], solo_a["b0.Kxx"])
    np.testing.assert_array_equal(together["b4.Fy"], solo_b["b4.Fy"])
    fy = [together[f"b{k}.Fy"][-1] for k in range(5)]
    assert len(set(np.round(fy, 6))) == 5          # five different loads, five answers
