"""The run report in a real browser: `cosimshaft run mc --stop-time 0.3` writes
report.html; headless Chromium (Debian's /usr/bin/chromium, driven by playwright; no
network: the context is offline) opens it from the file, and the page must show its
title and heading, every figure decoded (``img.complete && img.naturalWidth > 0``), the
summary table with its rows in display units, and no script error or outside request.

A screenshot of the first screen is taken; with $COSIMSHAFT_REPORT_SCREENSHOT naming a
path, it is copied there (the README's docs/report.png).

Chromium comes from .ci/sysdeps.sh (the Debian package), playwright from the ``test``
extra; never playwright's own browser download. Without them the test is skipped, except
in CI (CI=true), where it fails.
"""
import json
import os
import shutil
from pathlib import Path

import pytest

from cosimshaft.cli import main

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1100, "height": 1700}


def _need(ok: bool, why: str) -> None:
    if not ok:
        if os.environ.get("CI") == "true":
            pytest.fail(why)
        pytest.skip(why)


@pytest.fixture(scope="module")
def report(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("mc")
    assert main(["run", "mc", "--stop-time", "0.3", "--fmus", str(fmu_dir), "--out", str(out)]) == 0
    return out / "report.html"


@pytest.fixture(scope="module")
def page(report):
    _need(CHROMIUM.is_file(), f"{CHROMIUM} not installed (bash .ci/sysdeps.sh installs Debian's chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _need(False, "playwright not installed (pip install -e '.[test]')")
    seen = {"requests": [], "errors": []}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            context = browser.new_context(viewport=VIEWPORT, offline=True)
            pg = context.new_page()
            pg.on("request", lambda r: seen["requests"].append(r.url))
            pg.on("pageerror", lambda e: seen["errors"].append(str(e)))
            pg.on("console", lambda m: seen["errors"].append(m.text) if m.type == "error" else None)
            pg.goto(report.resolve().as_uri(), wait_until="load")
            yield pg, seen
        finally:
            browser.close()


def test_report_renders_with_every_figure(page, report):
    pg, seen = page
    assert pg.title() == "cosimshaft run report: mc"
    assert pg.inner_text("h1") == "Run report: mc"
    for section in ("Summary", "Torsional", "Lateral", "Scenario"):
        assert pg.locator(f"h2:text-is('{section}')").count() == 1, section
    imgs = pg.evaluate("[...document.images].map(i => ({ok: i.complete && i.naturalWidth > 0, "
                       "w: i.naturalWidth, src: i.src.slice(0, 22), alt: i.alt}))")
    assert len(imgs) >= 7, imgs                  # 4 torsional + orbits, pin contact, piston errors
    assert all(i["ok"] and i["w"] > 500 for i in imgs), [i for i in imgs if not i["ok"]]
    assert all(i["src"] == "data:image/png;base64," for i in imgs)
    alts = {i["alt"] for i in imgs}
    assert {"Coupling torque over time", "Order spectra of the coupling torque", "Crank speed",
            "Main-journal orbits", "Crosshead-pin contact", "Piston motion errors"} <= alts, alts
    # offline and self-contained: the page itself is the only request; no script errors
    assert seen["requests"] == [report.resolve().as_uri()], seen["requests"]
    assert not seen["errors"], seen["errors"]


def test_summary_table_rows_in_display_units(page, report):
    pg, _ = page
    s = json.loads((report.parent / "summary.json").read_text())
    rows = pg.eval_on_selector_all("#summary-table tbody tr",
                                   "rs => rs.map(r => [...r.cells].map(c => c.innerText.trim()))")
    data = {r[0]: r[1:] for r in rows if len(r) == 5}
    assert len(data) >= 20, rows
    value, unit, window, revs = data["mean crank speed (journal 1)"]
    assert unit == "rpm" and float(value) == pytest.approx(s["omega_mean"] * 30 / 3.141592653589793, abs=0.051)
    assert int(revs) == s["window_revolutions"]
    start, end = (float(x) for x in window.split("–"))
    assert end == pytest.approx(0.3, abs=1e-4) and 0.0 < start < end
    value, unit, *_ = data["peak |coupling torque|, crankshaft end"]
    assert unit == "kN·m" and float(value) == pytest.approx(s["peak_T_crank_end"] / 1e3, abs=5.1e-4)
    units = {label.split(" (")[0]: cells[1] for label, cells in data.items()}
    assert units["max rub depth"] == "µm" and units["max pin penetration"] == "µm"
    assert units["peak equivalent stress estimate"] == "MPa"
    assert units["peak cylinder pressure, head end"] == "bar (abs.)"
    assert pg.locator("#components tbody tr").count() == 7          # motor, gas, crank, 4 bearings
    assert pg.locator("#orders td").count() == 11


def test_screenshot(page, tmp_path):
    pg, _ = page
    shot = tmp_path / "report.png"
    pg.screenshot(path=str(shot), full_page=False)
    head = shot.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    assert (width, height) == (VIEWPORT["width"], VIEWPORT["height"])
    assert 20_000 < shot.stat().st_size < 400_000, shot.stat().st_size
    target = os.environ.get("COSIMSHAFT_REPORT_SCREENSHOT")
    if target:
        Path(target).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, target)
