"""The command line: version, help, simulate a small scene, bench JSON, error exit codes."""

import json
import subprocess
import sys
import textwrap

import pytest

from surrogate_cal.cli import main

SCENE = textwrap.dedent(
    """
    name: tiny
    seed: 4
    duration: 0.05
    domain: {lower: [-0.03, -0.03, -0.005], upper: [0.03, 0.03, 0.06]}
    materials:
      soil: {density: 1250, shear_modulus: 1.0e6, poisson_ratio: 0.3}
      steel: {density: 7850, shear_modulus: 7.9e10, poisson_ratio: 0.3}
    interactions:
      - {materials: [soil, soil], restitution: 0.5, static_friction: 0.5, rolling_friction: 0.1}
      - {materials: [soil, steel], restitution: 0.5, static_friction: 0.3, rolling_friction: 0.05}
    templates:
      ball: {spheres: [[0, 0, 0, 0.003]]}
    insertions:
      - {name: fill, material: soil, mixture: {ball: 0.5, dual_sphere: 0.5}, count: 40,
         region: {kind: box, lower: [-0.02, -0.02, 0.01], upper: [0.02, 0.02, 0.05]}}
    walls:
      - {name: floor, kind: plane, material: steel, point: [0, 0, 0], normal: [0, 0, 1]}
      - {name: bin, kind: cylinder, material: steel, base_center: [0, 0, 0], axis: [0, 0, 1], radius: 0.028, height: 0.05}
    outputs: {interval: 0.025, format: csv, vtk: true, wall_force_interval: 0.005}
    """
)


def test_version_and_help():
    out = subprocess.run([sys.executable, "-m", "surrogate_cal.cli", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.startswith("surrogate-cal ")
    out = subprocess.run([sys.executable, "-m", "surrogate_cal.cli", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "simulate" in out.stdout and "bench" in out.stdout


def test_simulate_writes_states_forces_vtk_and_record(tmp_path, capsys):
    scene = tmp_path / "tiny.yaml"
    scene.write_text(SCENE)
    out = tmp_path / "out"
    assert main(["simulate", str(scene), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["bodies"] == 40 and summary["steps"] > 0
    assert (out / "series.pvd").is_file() and (out / "walls_force.csv").is_file()
    assert sorted(p.name for p in (out / "vtk").iterdir())[:2] == ["particles_000000.vtp", "particles_000001.vtp"]
    assert (out / "vtk" / "wall_bin_000000.vtp").is_file()
    bodies = (out / "particles" / "bodies_000001.csv").read_text().splitlines()
    assert len(bodies) == 41 and bodies[0].startswith("id,template,material,mass,x,y,z")
    record = json.loads((out / "run.json").read_text())
    assert record["seed"] == 4 and "numba" in record["versions"] and record["config"]["name"] == "tiny"
    rows = (out / "walls_force.csv").read_text().splitlines()
    assert rows[0].startswith("time,wall,fx") and len(rows) == 1 + 2 * 10


def test_simulate_bad_scene_exits_2_with_key_in_message(tmp_path, capsys):
    scene = tmp_path / "bad.yaml"
    scene.write_text(SCENE.replace("restitution: 0.5, static_friction: 0.5", "restitution: 1.5, static_friction: 0.5"))
    assert main(["simulate", str(scene), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "restitution" in err and "1.5" in err


def test_bench_json_has_the_documented_keys(capsys):
    assert main(["bench", "--json", "--threads", "1", "--spheres", "200", "--fill-steps", "200", "--steps", "100"]) == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("spheres", "steps", "threads", "seconds", "sphere_steps_per_s"):
        assert key in res
    assert res["spheres"] == 200 and res["steps"] == 100 and res["threads"] == 1
    assert res["sphere_steps_per_s"] == pytest.approx(200 * 100 / res["seconds"])


def test_parquet_output(tmp_path):
    pytest.importorskip("pyarrow")
    import pandas as pd

    scene = tmp_path / "tiny.yaml"
    scene.write_text(SCENE.replace("format: csv, vtk: true", "format: parquet, vtk: false"))
    assert main(["simulate", str(scene), "--out", str(tmp_path / "o")]) == 0
    df = pd.read_parquet(tmp_path / "o" / "particles" / "bodies_000001.parquet")
    assert len(df) == 40 and {"x", "y", "z", "v_x", "omega_z", "q0"} <= set(df.columns)
    assert not (tmp_path / "o" / "vtk").exists() or not any((tmp_path / "o" / "vtk").iterdir())


def test_bench_tiles_and_kernel_profile(capsys):
    """--spheres 6000 lays the filled 3000-sphere bed out twice (same contacts per sphere, bodies
    in Z-order); --kernels times every kernel of a step; a size that is neither <= 3000 nor a
    multiple of 3000 is refused naming the allowed sizes."""
    from dem.bench import tile_counts
    from core.errors import ConfigError

    assert tile_counts(3000) == (1, 1) and tile_counts(30000) == (2, 5) and tile_counts(300000) == (10, 10)
    with pytest.raises(ConfigError, match="multiple of 3000"):
        tile_counts(4500)
    from dem.bench import run_bench

    res = run_bench(threads=1, n_spheres=6000, fill_steps=300, bench_steps=50, kernels=True, tile_base_extra_steps=0)
    assert res["spheres"] == 6000 and res["tiles"] == [1, 2] and res["tile_order"] == "morton"
    assert res["state_bytes_per_sphere"] > 0 and res["insertion_seconds"] > 0
    k = res["kernel_us"]
    assert {"kick", "drift", "sphere_pair_forces", "body_forces", "wall_totals", "rebuild", "step"} <= set(k)
    assert all(v > 0 for v in k.values())
    assert k["step"] == pytest.approx(sum(v for n, v in k.items() if n not in ("rebuild", "step")) + k["kick"])
