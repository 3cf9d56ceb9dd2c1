"""The import rules of the layers: core (errors, validation kit) <- dem (the engine) <- experiments
(the virtual lab tests) <- surrogate_cal (calibration, loop, CLI). A package may import only from
the layers below it, and the statistical parts of surrogate_cal (surrogates, designs, search, the
RSM, sensitivity) nothing from the engine: they import and work with numba blocked."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LAYERS = ("core", "dem", "experiments", "surrogate_cal")
# surrogate_cal modules that must not need the engine (nor numba)
ENGINE_FREE = ("surrogate_cal.surrogates", "surrogate_cal.surrogates.gp", "surrogate_cal.surrogates.pce",
               "surrogate_cal.surrogates.rsm2", "surrogate_cal.surrogates.base", "surrogate_cal.design.doe",
               "surrogate_cal.chain.search", "surrogate_cal.surrogates.rsm", "surrogate_cal.surrogates.sensitivity")


def _imported_packages(path: Path) -> set[str]:
    """The top-level packages of this project that a file imports anywhere (functions included)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out & set(LAYERS)


@pytest.mark.parametrize("layer", LAYERS)
def test_a_layer_imports_only_from_the_layers_below(layer):
    above = set(LAYERS[LAYERS.index(layer) + 1:])
    bad = {str(p.relative_to(ROOT)): sorted(_imported_packages(p) & above)
           for p in sorted((ROOT / layer).rglob("*.py")) if _imported_packages(p) & above}
    assert not bad, f"imports from a layer above {layer}: {bad}"


def test_the_rule_is_seen_by_the_check(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("def f():\n    from surrogate_cal.cli import main\n    import experiments.config\n")
    assert _imported_packages(f) == {"surrogate_cal", "experiments"}


def test_statistics_import_and_fit_without_the_engine():
    """One fresh interpreter with numba blocked imports every engine-free module and fits a
    Gaussian process; none of them may have pulled in the engine or the lab tests."""
    code = (
        "import sys\n"
        "sys.modules['numba'] = None  # any import of numba now fails\n"
        "import importlib\n"
        f"for m in {list(ENGINE_FREE)!r}:\n"
        "    importlib.import_module(m)\n"
        "assert not any(k == 'dem' or k.startswith(('dem.', 'experiments')) for k in sys.modules), "
        "sorted(k for k in sys.modules if k.startswith(('dem', 'experiments')))\n"
        "import numpy as np\n"
        "from surrogate_cal.surrogates import make_surrogate\n"
        "x = np.linspace(0, 1, 12)[:, None]\n"
        "m = make_surrogate('gp').fit(x, np.sin(3 * x[:, 0]))\n"
        "assert abs(float(m.predict(np.array([[0.5]]))[0]) - np.sin(1.5)) < 0.05\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]


def test_the_numba_block_is_seen():
    code = "import sys\nsys.modules['numba'] = None\nimport dem.jit\n"
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode != 0 and "numba" in r.stderr


def test_lab_unit_aliases_come_from_the_tests_that_declare_them():
    from pydantic import BaseModel

    from experiments import registry
    from experiments.conditions import aliases_for, resolve_alias
    from experiments.registry import ConditionAlias, condition_aliases, register

    table = condition_aliases()
    assert table["mass_g"].paths == {"repose": "experiments.repose.sample.mass",
                                     "sliding": "experiments.sliding.sample.mass"}
    assert table["speed_kmh"].paths == {"draft": "experiments.draft.speed_kmh"}

    class _Sample(BaseModel):
        mass: float = 0.1

    class _Settings(BaseModel):
        sample: _Sample = _Sample()

    class _Clash:  # a test that gives a shared alias another unit is refused when it registers
        name, quantity, unit, Settings = "_clash_test", "x", "-", _Settings
        aliases = {"mass_g": ConditionAlias("sample.mass", 1.0, "kg", "sample mass")}

        def run(self):
            pass

    with pytest.raises(TypeError, match="mass_g"):
        register(_Clash)
    assert "_clash_test" not in registry.experiment_names()

    class _Weigh(_Clash):  # registered after the reader was imported: its aliases count at once
        name = "_weigh_test"
        aliases = {"mass_g": ConditionAlias("sample.mass", 1e-3, "g -> kg", "sample mass")}

    register(_Weigh)
    try:
        assert aliases_for("_weigh_test") == ["mass_g"]
        assert resolve_alias("_weigh_test", "mass_g", 250) == ("experiments._weigh_test.sample.mass", 0.25)
    finally:
        del registry._REGISTRY["_weigh_test"]
