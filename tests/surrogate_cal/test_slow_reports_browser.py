"""The five HTML reports as a person sees them: rendered in headless Chromium (Debian's
``chromium``, driven by Playwright) at a laptop width of 1366 x 768.

Made on the analytic test (no DEM; about 4 minutes on 2 cores, most of it the model loop's
diagnosis): report.html (`run`), compare.html (`compare`), adaptive.html (`adaptive`) and
model.html (`synth` + `diagnose` of a hidden cohesion), multi_fidelity.html (`multi-fidelity` on
two presets of the analytic test). Checked for each: every image loads
(natural width > 0), the page does not scroll sideways, no table cell shows raw JSON or a repr
(tests/helpers/reports.py), the provenance is folded in a <details> element. A screenshot of every
screen of each page is kept under ``$SURROGATE_CAL_ARTIFACTS/reports`` (default: this test's
temporary folder, printed at the end).

Needs ``chromium`` (apt-get install chromium) and ``playwright`` (pip install -e '.[browser]'):
without them the test is skipped, unless ``SURROGATE_CAL_REQUIRE_BROWSER=1`` (set by .ci/run)
makes that a failure. Run: ``python -m pytest -m slow tests/surrogate_cal/test_slow_reports_browser.py``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import yaml

from surrogate_cal.cli import main
from helpers.reports import report_problems
from helpers.configs import two_fidelity_config, write_loop_config
from helpers.paths import DATA
from helpers.configs import toy_pipeline_config

pytestmark = pytest.mark.slow
WIDTH, HEIGHT = 1366, 768
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _browser_or_skip():
    try:
        from playwright.sync_api import sync_playwright  # noqa: F401
    except ImportError:
        missing = "playwright (pip install -e '.[browser]')"
    else:
        missing = None if CHROMIUM else "chromium (apt-get install chromium)"
    if missing:
        if os.environ.get("SURROGATE_CAL_REQUIRE_BROWSER") == "1":
            pytest.fail(f"the browser check needs {missing}")
        pytest.skip(f"the browser check needs {missing}")
    return sync_playwright


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    raw, _ = toy_pipeline_config()
    raw.pop("_source")
    cal = raw["calibration"]
    cal["validation"] = {"design": {"kind": "latin_hypercube", "n": 8, "seed": 7}, "seed": 1001}
    cal["search"] = {"starts": 8, "trials": 20}
    cal["adaptive"] = {"initial": {"kind": "latin_hypercube", "n": 8, "seed": 3}, "batch": 2, "max_points": 30,
                       "tolerance": 0.01}
    cfg = out / "toy.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    for command in ("run", "compare", "adaptive"):
        assert main([command, str(cfg), "--out", str(out / command), "--workers", "2"]) == 0
    lcfg = write_loop_config(out)
    meas = out / "cohesion.csv"
    assert main(["synth", str(lcfg), "--truth", os.path.join(DATA, "truth_analytic_cohesion.yaml"),
                 "--out", str(meas), "--workers", "2"]) == 0
    assert main(["diagnose", str(lcfg), "--measurements", str(meas), "--out", str(out / "model"),
                 "--workers", "2"]) == 0
    mraw, _ = two_fidelity_config()
    mraw.pop("_source")
    mcfg = out / "two_fidelity.yaml"
    mcfg.write_text(yaml.safe_dump(mraw))
    assert main(["multi-fidelity", str(mcfg), "--preset", "paper", "--out", str(out / "mf"), "--workers", "2"]) == 0
    return {"report": out / "run" / "report.html", "compare": out / "compare" / "compare.html",
            "adaptive": out / "adaptive" / "adaptive.html", "model": out / "model" / "model.html",
            "multi_fidelity": out / "mf" / "multi_fidelity.html"}


@pytest.fixture(scope="module")
def page():
    sync_playwright = _browser_or_skip()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield browser
        browser.close()


@pytest.mark.parametrize("name", ["report", "compare", "adaptive", "model", "multi_fidelity"])
def test_report_reads_well_in_a_browser(name, reports, page, tmp_path_factory):
    path = reports[name]
    assert not report_problems(path), report_problems(path)
    tab = page.new_page(viewport={"width": WIDTH, "height": HEIGHT})
    try:
        tab.goto(path.as_uri())
        tab.wait_for_load_state("load")
        images = tab.evaluate("Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth])")
        assert images, "no image on the page"
        broken = [src for src, done, w in images if not (done and w > 0)]
        assert not broken, f"images that did not load: {broken}"
        scroll = tab.evaluate("document.documentElement.scrollWidth")
        assert scroll <= WIDTH, f"the page scrolls sideways at {WIDTH} px ({scroll} px wide)"
        assert tab.evaluate("document.querySelectorAll('details table').length") == 1, "provenance not folded"
        assert tab.evaluate("document.body.innerText").count("{\"") == 0, "raw JSON in the page's text"
        keep = Path(os.environ.get("SURROGATE_CAL_ARTIFACTS") or tmp_path_factory.getbasetemp()) / "reports"
        keep.mkdir(parents=True, exist_ok=True)
        height = tab.evaluate("document.documentElement.scrollHeight")
        for k, y in enumerate(range(0, min(height, 12 * HEIGHT), HEIGHT)):
            tab.evaluate(f"window.scrollTo(0, {y})")
            tab.screenshot(path=str(keep / f"{name}_{k + 1:02d}.png"))
        print(f"screenshots of {name}: {keep}")
    finally:
        tab.close()
