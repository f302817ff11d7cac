"""Sweeps (cosim/sweep.py, `cosimshaft sweep`): grid and parameter mapping, ranking, resume,
failed cases, bad input.

References: unit conversions in closed form (mm -> m, MPa -> Pa, rpm -> rad/s); rank sums
worked out by hand on synthetic records; the physics of the discharge pressure (peak rod
load and stress grow with Pd) and of a control axis that the scenario cannot feel (rub
friction on rigid journals must change nothing, bit for bit); a rerun after deleting or
truncating case files must run exactly those cases and reproduce their metrics.
"""
import json
import math
import os
import shutil

import pytest

from cosimshaft.cli import load_system, main
from cosimshaft.cosim import sweep as sw

STOP = 0.25          # s: 6 revolutions, enough for the steady window's 5 whole ones


# ---- pure: parsing, mapping, ranking, store --------------------------------------------------
def test_parse_values():
    assert sw.parse_values(" 0.07, 0.10,0.13", "--cpc") == (0.07, 0.10, 0.13)
    for bad, what in (("", "empty"), ("0.07,,0.1", "empty entry"), ("0.07,x", "'x' is not a number"),
                      ("nan", "not finite"), ("0.1,0.1", "twice")):
        with pytest.raises(sw.SweepError, match=what):
            sw.parse_values(bad, "--cpc")


def test_axes_map_to_the_fmu_parameters_in_si():
    mc = load_system("mc")
    cpc = sw.axis_overrides("cpc", 0.07, mc)
    assert cpc == {f"crank.clearance_{i}": 7e-5 for i in range(1, 5)}          # 0.07 mm, exactly
    sbc = sw.axis_overrides("sbc", 0.13, mc)
    # the films and the crank train's rub limit describe one bearing: both get c
    assert sbc == {**{f"bearing{j}.c": 1.3e-4 for j in range(1, 5)},
                   **{f"crank.c_bearing_{j}": 1.3e-4 for j in range(1, 5)}}
    assert sw.axis_overrides("pd", 2.8, mc) == {f"gas.Pd_{i}": 2.8e6 for i in range(1, 5)}
    rpm = sw.axis_overrides("rpm", 1200.0, mc)
    w = 1200.0 * math.pi / 30.0
    assert rpm == {"motor.rpm_set": 1200.0, "crank.omega0": w,
                   **{f"bearing{j}.omega_nominal": w for j in range(1, 5)}}
    assert sw.axis_overrides("crank.k_coupling", 9e5, mc) == {"crank.k_coupling": 9e5}


def _rec(key, status="ok", **m):
    return {"key": key, "status": status, "metrics": m, "error": "" if status == "ok" else "boom"}


def test_rank_sum_and_lexicographic_by_hand():
    recs = [_rec("A", peak_stress=1.0, angular_amplitude=3.0, max_rub=2.0, resonance_count=1),
            _rec("B", peak_stress=2.0, angular_amplitude=1.0, max_rub=1.0, resonance_count=1),
            _rec("C", peak_stress=3.0, angular_amplitude=2.0, max_rub=3.0, resonance_count=0),
            _rec("D", status="failed")]
    r = sw.rank(recs)
    # ranks: stress A1 B2 C3; angle A3 B1 C2; rub A2 B1 C3; resonance C1, A and B share 2 and 3
    assert r.score == {0: 8.5, 1: 6.5, 2: 9.0}
    assert r.order == [1, 0, 2] and r.failed == [3]
    assert sw.rank(recs, "lexicographic").order == [0, 1, 2]      # peak stress decides first
    # a criterion no case has (rigid journals report no rub) is left out and said so
    recs2 = [_rec("A", peak_stress=2.0, angular_amplitude=1.0, max_rub=None, resonance_count=1),
             _rec("B", peak_stress=1.0, angular_amplitude=2.0, max_rub=None, resonance_count=1)]
    r2 = sw.rank(recs2)
    assert r2.dropped == ["max_rub"] and "max_rub" in r2.explain()
    assert r2.score == {0: 4.5, 1: 4.5} and r2.order == [1, 0]    # equal sums: stress breaks the tie


def test_store_skips_half_written_and_foreign_files(tmp_path):
    st = sw.CaseStore(tmp_path / "cases")
    st.write(_rec("k1", peak_stress=1.0))
    assert st.load("k1")["metrics"] == {"peak_stress": 1.0}
    text = st.path("k1").read_text()
    st.path("k1").write_text(text[: len(text) // 2])          # a kill while writing by hand
    assert st.load("k1") is None
    st.path("k2").write_text(json.dumps(_rec("other")))        # a file under the wrong name
    assert st.load("k2") is None
    assert not list((tmp_path / "cases").glob("*.tmp*"))


@pytest.mark.parametrize("field, value, says", [
    ("metrics", "oops", "metrics is str, not a mapping"),
    ("metrics", {"peak_stress": "abc"}, "metric peak_stress = 'abc' is not a number"),
    ("params", [1, 2], "params is list, not a mapping"),
])
def test_store_reruns_a_malformed_case_with_a_warning(tmp_path, capsys, field, value, says):
    """Before: a stored "metrics" string was an AttributeError traceback on every rerun, a
    metric "abc" was shown as a dash and ranked last without a word."""
    st = sw.CaseStore(tmp_path / "cases")
    rec = _rec("k1", peak_stress=1.0)
    rec[field] = value
    st.path("k1").parent.mkdir(parents=True)
    st.path("k1").write_text(json.dumps(rec))
    assert st.load("k1") is None                                 # so the case runs again
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"sweep: {st.path('k1')}: {says}; running the case again"], err


def test_case_key_follows_the_resolved_system(fmu_dir):
    ideal = load_system("ideal")
    a = sw.plan(ideal, [sw.Axis("pd", (2.0, 3.0))], fmu_dir, STOP)
    b = sw.plan(ideal, [sw.Axis("pd", (3.0, 2.0))], fmu_dir, STOP)
    c = sw.plan(ideal, [sw.Axis("pd", (2.0,))], fmu_dir, 2 * STOP)
    assert a[0].key == b[1].key and a[1].key == b[0].key      # same case, any grid order
    assert a[0].key != a[1].key and c[0].key != a[0].key      # another value or stop time: new case
    assert ideal.experiment.stop_time == 1.0                   # plan leaves the caller's system alone


def test_interrupted_sweep_resumes_where_it_stopped(fmu_dir, tmp_path):
    """In this process, before the LocalCluster below starts: its workers must still import
    the installed package although the FMUs run here put their bundled copy on sys.path."""
    axes = [sw.Axis("pd", (1.6, 2.4, 3.2))]
    cases = sw.plan(load_system("ideal"), axes, fmu_dir, 0.2)
    store = sw.CaseStore(tmp_path / "cases")

    def stop_after_first(rec):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sw.run_sweep(cases, axes, store, fmu_dir, progress=False, on_record=stop_after_first)
    assert len(list(store.dir.glob("*.json"))) == 1
    res = sw.run_sweep(cases, axes, store, fmu_dir, progress=False)
    assert (res.reused, res.ran, res.failed) == (1, 2, 0)
    assert len(list(store.dir.glob("*.json"))) == 3


# ---- on a LocalCluster -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def client():
    c = sw.local_client(2)
    yield c
    cluster = c.cluster
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def pd_sweep(fmu_dir, client, tmp_path_factory):
    """2 × 2 on the ideal train: discharge pressure 1.6 / 3.2 MPa × rub friction 0.1 / 0.2."""
    out = tmp_path_factory.mktemp("sweep")
    axes = [sw.Axis("pd", (1.6, 3.2)), sw.Axis("crank.mu_rub", (0.1, 0.2))]
    cases = sw.plan(load_system("ideal"), axes, fmu_dir, STOP)
    store = sw.CaseStore(out / "sweep" / "cases")
    res = sw.run_sweep(cases, axes, store, fmu_dir, client=client, progress=False)
    return out, axes, cases, res


def test_workers_import_the_installed_package(client):
    """Not the copy bundled in an FMU that the in-process test above put on sys.path."""
    import cosimshaft
    where = client.run(lambda: __import__("cosimshaft").__file__)
    assert len(where) == 2 and set(where.values()) == {cosimshaft.__file__}


def test_two_by_two_on_two_workers_ranks_by_discharge_pressure(pd_sweep):
    """Known order: the peak rod gas load of a double-acting cylinder grows by ΔPd × piston
    area (1.6 MPa × 214 cm² ≈ 34 kN per cylinder here, bore 165 mm), and the crank-end
    torque and the fillet stress with it, so both Pd = 1.6 MPa configurations must rank
    above both 3.2 MPa ones. (This holds for ideal pins; with pin clearance a lighter gas load lets
    the pins cross the clearance harder and the stress can fall with Pd — README, Sweeps.)
    The second axis is a control: the rub law never acts on the ideal scenario's rigid
    journals, so its two values must give identical metrics. The angular amplitude need
    not follow Pd (the reciprocating inertia torque dominates it; over 1 s it even falls
    a little), so under rank sums the stress decides directly or through the documented
    tie-break (equal sums ordered by peak stress first); resonance points and rub tie."""
    out, axes, cases, res = pd_sweep
    assert (res.ran, res.reused, res.failed) == (4, 0, 0)
    assert all(r["worker"].rsplit(":", 1)[1] != str(os.getpid()) for r in res.records)  # on workers
    m = {(c.params["pd"], c.params["crank.mu_rub"]): r["metrics"] for c, r in zip(cases, res.records)}
    for mu in (0.1, 0.2):
        assert m[(3.2, mu)]["peak_stress"] > 1.3 * m[(1.6, mu)]["peak_stress"]
        assert m[(3.2, mu)]["peak_T_crank_end"] > 1.3 * m[(1.6, mu)]["peak_T_crank_end"]
    for pd in (1.6, 3.2):
        assert m[(pd, 0.1)] == m[(pd, 0.2)]
    for method in sw.RANK_METHODS:
        ranking = sw.rank(res.records, method)
        top = {cases[i].params["pd"] for i in ranking.order[:2]}
        assert top == {1.6}, method
        assert ranking.dropped == []
    ranking = sw.rank(res.records)
    csv_path, md_path = sw.write_tables(res, ranking, out / "sweep")
    lines = csv_path.read_text().splitlines()
    assert len(lines) == 5 and lines[0].startswith("pd [MPa],crank.mu_rub,status,rank,rank sum")
    assert "rank sum" in md_path.read_text() and "## Ranking" in md_path.read_text()
    from cosimshaft.analysis.sweep_plots import plot_sweep
    png = plot_sweep(res, sw.CRITERIA, out / "sweep" / "heatmap.png")
    assert png.stat().st_size > 20_000


def test_resume_runs_only_the_missing_cases(pd_sweep, tmp_path, capsys, fmu_dir):
    """Delete one case file and truncate another (a kill mid-write): the rerun runs
    exactly those two, reuses the others and reproduces the deleted case's metrics."""
    src, axes, cases, res = pd_sweep
    shutil.copytree(src / "sweep" / "cases", tmp_path / "sweep" / "cases")
    store = sw.CaseStore(tmp_path / "sweep" / "cases")
    store.path(cases[0].key).unlink()
    p = store.path(cases[3].key)
    p.write_text(p.read_text()[:40])
    capsys.readouterr()
    assert main(["sweep", "--scenario", "ideal", "--pd", "1.6,3.2", "--set", "crank.mu_rub=0.1,0.2",
                 "--stop-time", str(STOP), "--workers", "0", "--fmus", str(fmu_dir),
                 "--out", str(tmp_path), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "2 already in" in out and "2 case(s) run, 2 reused, 0 failed" in out
    for k in (0, 3):
        assert store.load(cases[k].key)["metrics"] == res.records[k]["metrics"]


def test_failed_case_is_recorded_and_the_rest_runs(fmu_dir, client, tmp_path):
    """restitution_1 = 1.5 passes the name check but the crank train refuses it at
    initialisation (a coefficient of restitution lies in (0, 1])."""
    axes = [sw.Axis("crank.restitution_1", (0.5, 1.5))]
    cases = sw.plan(load_system("ideal"), axes, fmu_dir, 0.2)
    store = sw.CaseStore(tmp_path / "sweep" / "cases")
    res = sw.run_sweep(cases, axes, store, fmu_dir, client=client, progress=False)
    ok, bad = res.records
    assert ok["status"] == "ok" and ok["metrics"]["peak_stress"] > 0
    assert bad["status"] == "failed" and "restitution_1" in bad["error"] and "MasterError" in bad["error"]
    assert store.load(cases[1].key)["status"] == "failed"       # written, so a rerun skips it
    ranking = sw.rank(res.records)
    assert ranking.order == [0] and ranking.failed == [1]
    _, rows = sw.table_rows(res, ranking)
    assert rows[1][1] == "failed" and "restitution_1" in rows[1][-2]
    again = sw.run_sweep(cases, axes, store, fmu_dir, client=client, progress=False)
    assert (again.ran, again.reused) == (0, 2)
    # a blow-up mid-run: pin penetration beyond blowup_factor × clearance discards the step
    axes = [sw.Axis("crank.blowup_factor", (0.01,))]
    cases = sw.plan(load_system("cpc"), axes, fmu_dir, 0.2)
    (rec,) = sw.run_sweep(cases, axes, store, fmu_dir, client=client, progress=False).records
    assert rec["status"] == "failed" and "blowup_factor" in rec["error"] and "discard" in rec["error"]


def _exit_at_high_speed(result, system):
    """Metrics stand-in that kills its worker process for one case (as a crashing FMU would)."""
    if system.components["motor"].parameters["rpm_set"] > 1450:
        os._exit(3)
    return {"peak_stress": 1.0}


def test_a_dying_worker_fails_its_case_only(fmu_dir, tmp_path):
    """The scheduler gives up on a case whose worker died (allowed-failures 0 here, 3 by
    default); the case is recorded as failed, the other one finishes."""
    import dask
    import distributed  # noqa: F401  (its defaults must be in dask's config before the override)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        c = sw.local_client(1)
    try:
        axes = [sw.Axis("rpm", (1400.0, 1486.0))]
        cases = sw.plan(load_system("ideal"), axes, fmu_dir, 0.05)
        res = sw.run_sweep(cases, axes, sw.CaseStore(tmp_path), fmu_dir, client=c, progress=False,
                           metrics=_exit_at_high_speed)
    finally:
        cluster = c.cluster
        c.close()
        cluster.close()
    ok, dead = res.records
    assert ok["status"] == "ok" and ok["metrics"] == {"peak_stress": 1.0}
    assert dead["status"] == "failed" and "KilledWorker" in dead["error"]


def test_cli_runs_on_an_existing_scheduler(client, fmu_dir, tmp_path, capsys):
    """--scheduler ADDRESS: the case runs on that cluster's workers, the files are written."""
    workers = {f"{w['host']}:{w['pid']}" for w in client.run(
        lambda: {"host": __import__("socket").gethostname(), "pid": __import__("os").getpid()}).values()}
    assert main(["sweep", "--scenario", "ideal", "--rpm", "1486", "--stop-time", "0.2",
                 "--scheduler", client.scheduler.address, "--fmus", str(fmu_dir),
                 "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"scheduler {client.scheduler.address}" in out and "1 case(s) run, 0 reused, 0 failed" in out
    (rec_file,) = (tmp_path / "sweep" / "cases").glob("*.json")
    assert json.loads(rec_file.read_text())["worker"] in workers
    for f in ("table.csv", "table.md", "heatmap.png"):
        assert (tmp_path / "sweep" / f).stat().st_size > 0


def _peak_only(result, system):
    """Metrics stand-in: enough for the record, no modal analysis."""
    return {"peak_T_crank_end": float(abs(result["crank.T_crank_end"]).max())}


def test_a_multithreaded_worker_runs_one_case_at_a_time(fmu_dir, tmp_path):
    """An existing cluster may run workers with several threads; FMUs are not thread-safe,
    so the cases of one process must not overlap in time."""
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": ":0"}, silence_logs=40) as cluster, \
            Client(cluster) as c:
        axes = [sw.Axis("pd", (2.0, 3.0))]
        cases = sw.plan(load_system("ideal"), axes, fmu_dir, 0.1)
        res = sw.run_sweep(cases, axes, sw.CaseStore(tmp_path), fmu_dir, client=c, progress=False,
                           metrics=_peak_only)
    a, b = sorted(res.records, key=lambda r: r["started"])
    assert a["status"] == b["status"] == "ok" and a["worker"] == b["worker"]
    assert b["started"] >= a["finished"]
    assert b["metrics"]["peak_T_crank_end"] > a["metrics"]["peak_T_crank_end"]   # Pd 3.0 > 2.0


# ---- bad input: one error before any run, exit 2 -------------------------------------------
@pytest.mark.parametrize("args, message", [
    (["--cpc", "0.1", "--set", "crank.nonexistent=1,2"], "crank (CrankTrain) has no parameter 'nonexistent'"),
    (["--set", "nobody.k=1,2"], "unknown component 'nobody'"),
    (["--set", "gas.Ps1=1e6"], "did you mean Ps_1"),
    ([], "empty grid"),
    (["--cpc", ""], "--cpc: empty list of values"),
    (["--cpc", "0.07,abc"], "'abc' is not a number"),
    (["--set", "crank.k_coupling=1e6,stiff"], "'stiff' is not a number"),
    (["--scenario", "cpc", "--sbc", "0.1"], "rigid main journals"),
    (["--pd", "0.9"], "discharge pressure 0.9 MPa is not above its suction pressure 1 MPa"),
    (["--sbc", "0.1", "--set", "bearing2.c=1e-4"], "bearing2.c is set by both --sbc and --set bearing2.c"),
    (["--set", "crank.journal_support=1,2"], "is a String parameter"),
    (["--set", "motor.poles=4,5.5"], "motor.poles is an Integer parameter; 5.5 is not an integer"),
    (["--rpm", "1486", "--scheduler", "nonsense"], "--scheduler nonsense: missing port number"),
])
def test_bad_input_stops_before_any_run(args, message, fmu_dir, tmp_path, capsys):
    assert main(["sweep", *args, "--fmus", str(fmu_dir), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err, err
    assert not (tmp_path / "sweep").exists()
