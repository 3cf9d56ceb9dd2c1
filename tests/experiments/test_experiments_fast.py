"""The virtual tests on the `fast` preset: responses move the right way, runs repeat exactly for a
seed, and seed replicates scatter (the spread is printed and recorded; it is the DEM noise).

Each run takes 5-20 s here; the whole module about 2-3 minutes.
"""

import json

import numpy as np
import pytest

from experiments.run import replicate_summary, run_experiment
from surrogate_cal.cli import main

PAPER = "configs/paper.yaml"


def repose(seed, **params):
    return run_experiment(PAPER, "repose", "fast", tuple(params.items()), seed)


def sliding(seed, **params):
    sets = (("experiments.sliding.sample.mass", 0.05),) + tuple(params.items())
    return run_experiment(PAPER, "sliding", "fast", sets, seed)


def mean_value(results):
    return float(np.mean([r.value for r in results]))


@pytest.fixture(scope="module")
def static_pair():
    lo = [repose(s, **{"soil_soil.static_friction": 0.3}) for s in (1, 2)]
    hi = [repose(s, **{"soil_soil.static_friction": 0.7}) for s in (1, 2)]
    return lo, hi


def test_repose_rises_with_soil_soil_static_friction(static_pair, record_property):
    lo, hi = static_pair
    record_property("repose_static_0.3", [r.value for r in lo])
    record_property("repose_static_0.7", [r.value for r in hi])
    assert mean_value(hi) > mean_value(lo) + 3.0, ([r.value for r in lo], [r.value for r in hi])


def test_repose_rises_with_soil_soil_rolling_friction(record_property):
    lo = [repose(s, **{"soil_soil.rolling_friction": 0.14}) for s in (1, 2)]
    hi = [repose(s, **{"soil_soil.rolling_friction": 0.4}) for s in (1, 2)]
    record_property("repose_rolling_0.14", [r.value for r in lo])
    record_property("repose_rolling_0.4", [r.value for r in hi])
    assert mean_value(hi) > mean_value(lo) + 5.0, ([r.value for r in lo], [r.value for r in hi])


def test_sliding_rises_with_soil_steel_static_friction(record_property):
    lo = sliding(1, **{"soil_steel.static_friction": 0.3})
    hi = sliding(1, **{"soil_steel.static_friction": 0.6})
    record_property("sliding_static", [lo.value, hi.value])
    assert np.isfinite(lo.value) and np.isfinite(hi.value)
    assert hi.value > lo.value + 3.0, (lo.value, hi.value)


def test_same_seed_repeats_exactly(static_pair, tmp_path):
    # the repeat also writes a VTK movie: recording frames must not change the run
    again = run_experiment(PAPER, "repose", "fast", (("soil_soil.static_friction", 0.3),
                                                     ("experiments.repose.movie", 0.2)), 1, tmp_path)
    first = static_pair[0][0]
    assert again.value == first.value
    assert again.to_dict()["details"] == first.to_dict()["details"]  # every direction, profile point, count
    assert again.simulation["steps"] == first.simulation["steps"]
    frames = sorted(tmp_path.glob("movie/movie_*_particles.vtp"))
    t_end = again.simulation["simulated_s"]
    assert int(t_end / 0.2) <= len(frames) <= 1 + int(t_end / 0.2 + 1e-9)  # t = 0, then every 0.2 s
    assert (tmp_path / "movie" / "movie.pvd").exists()


def test_seed_replicates_spread_is_reported(static_pair, capsys):
    results = static_pair[1]
    summary = replicate_summary(results)
    assert summary["n"] == 2 and summary["seeds"] == [1, 2]
    assert summary["std"] > 0.0  # different seeds give different piles
    assert summary["min"] <= summary["mean"] <= summary["max"]
    with capsys.disabled():
        print(f"\nfast repose at soil_soil.static_friction = 0.7: seeds {summary['seeds']} -> "
              f"{[round(v, 2) for v in summary['values']]}, sd {summary['std']:.2f} deg")


def test_experiment_outputs(tmp_path):
    res = run_experiment(PAPER, "repose", "fast", (), 3, tmp_path)
    assert res.preset == "fast" and res.seed == 3 and res.unit == "deg"
    assert len(res.details["angles_deg"]) == 4
    assert res.details["directions_deg"] == [0.0, 90.0, 180.0, 270.0]
    assert 0.0 < res.value < 60.0
    assert abs(res.details["mass_inserted_kg"] - 0.2) < 0.001
    for f in ("repose_side_view.png", "repose_profiles.csv", "repose_final_spheres.csv", "result.json",
              "repose_final.pvd", "repose_final_particles.vtp"):
        assert (tmp_path / f).exists(), f
    record = json.loads((tmp_path / "result.json").read_text())
    assert record["preset"] == "fast" and record["versions"]["numpy"]
    assert record["parameters"]["soil_soil.static_friction"] == 0.56


def test_cli_experiment_json(tmp_path, capsys):
    rc = main(["experiment", "sliding", "--config", PAPER, "--preset", "fast", "--seed", "2",
               "--set", "experiments.sliding.sample.mass=0.03", "--set", "soil_steel.static_friction=0.4",
               "--out", str(tmp_path), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("experiment", "value", "unit", "preset", "seed", "wall_seconds", "details"):
        assert key in out
    assert out["experiment"] == "sliding" and out["preset"] == "fast" and out["seed"] == 2
    assert out["parameters"]["soil_steel.static_friction"] == 0.4
    assert out["overrides"]["experiments.sliding.sample.mass"] == 0.03
    assert len(out["details"]["plate_angle_deg"]) == len(out["details"]["displacement_m"])
    assert (tmp_path / "sliding_slip.png").exists()


def test_cli_replicates(tmp_path, capsys):
    rc = main(["experiment", "sliding", "--config", PAPER, "--preset", "fast", "--seed", "5", "--replicates", "2",
               "--set", "experiments.sliding.sample.mass=0.02", "--set", "experiments.sliding.tilt.max_angle_deg=30",
               "--out", str(tmp_path), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["replicates"]["seeds"] == [5, 6] and len(out["runs"]) == 2
    assert (tmp_path / "seed_5" / "result.json").exists() and (tmp_path / "replicates.json").exists()


def test_a_heap_too_small_to_read_is_a_measurement_error():
    from core.errors import MeasurementError

    with pytest.raises(MeasurementError, match=r"repose \(seed 1\): the pile cannot be read.*Pour more soil"):
        run_experiment(PAPER, "repose", "fast", (("experiments.repose.sample.mass", 0.004),), 1)


def test_deposit_larger_than_the_plate_is_refused():
    from core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"experiments.sliding.deposit.size.*larger than the plate"):
        run_experiment(PAPER, "sliding", "fast", (("experiments.sliding.deposit.size", [0.5, 0.05]),), 1)


def test_a_fixed_base_heap_two_to_four_diameters_high_reads_by_the_fixed_base_angle():
    # 15 g poured onto a 30 mm disc: the heap is too low for a flank (< 3 diameters) and the run reads
    # the fixed-base method's own angle atan(H / R_base), with a warning, instead of failing
    sets = (("experiments.repose.sample.mass", 0.015), ("experiments.repose.base", {"radius": 0.015}))
    res = run_experiment(PAPER, "repose", "fast", sets, 1)
    d = res.details
    assert d["readout"] == "fixed_base" and d["readouts_deg"]["flank"] is None
    assert "below 3 sphere diameters" in d["readouts_not_defined"]["flank"]
    height = d["pile_height_m"]
    assert res.value == pytest.approx(np.degrees(np.arctan2(height, 0.015)), rel=1e-12)
    assert 10.0 < res.value < 60.0 and any("the value is the fixed-base angle" in w for w in res.warnings)
    # asked for the flank on a plate, a heap this small still fails as before (above); asked for the
    # fixed-base read-out without a base, the config is refused
    from core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"measure.readout.*needs a fixed base.*fix: set base"):
        run_experiment(PAPER, "repose", "fast", (("experiments.repose.measure.readout", "fixed_base"),), 1)


def test_a_fixed_base_heap_without_a_floor_settles_by_the_particles_on_the_base():
    # a domain reaching 1 m below a 40 mm disc: what falls past the rim stays in the run for ~0.45 s of
    # free fall; counting every particle the run waits for them, counting those on the base it does not
    sets = (("experiments.repose.sample.mass", 0.03), ("experiments.repose.base", {"radius": 0.02}),
            ("experiments.repose.domain_margin", 1.0))
    every = run_experiment(PAPER, "repose", "fast", sets + (("experiments.repose.settle.region", "all"),), 1)
    on_base = run_experiment(PAPER, "repose", "fast", sets + (("experiments.repose.settle.region", "on_base"),), 1)
    assert every.details["settled"] and on_base.details["settled"]
    assert on_base.details["settle_time_s"] < every.details["settle_time_s"] - 0.2
    assert any("wholly below the floor" in w for w in on_base.warnings)  # still falling when it was read
    assert abs(on_base.value - every.value) < 2.0  # the heap on the base was already at rest
    from core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"experiments.draft.fill.settle.region: 'on_base' is not defined"):
        from experiments.setup import SettleSettings, run_until_settled

        run_until_settled(None, SettleSettings(region="on_base"), where="experiments.draft.fill.settle")


def test_the_heap_axis_and_the_exclusion_height_are_settings(static_pair):
    # read about the heap's own centroid: on a centred pour it is within a few mm of the funnel axis
    # and the angle agrees; spheres above an exclusion height are not on the heap
    funnel = static_pair[0][0]  # 200 g, seed 1, soil-soil static friction 0.3
    sets = (("soil_soil.static_friction", 0.3), ("experiments.repose.measure.axis", "centroid"))
    centroid = run_experiment(PAPER, "repose", "fast", sets, 1)
    ax = centroid.details["measurement"]["axis_point"]
    assert funnel.details["measurement"]["axis_point"] == [0.0, 0.0] and 0 < np.hypot(*ax) < 0.01  # the pour is centred
    assert abs(centroid.value - funnel.value) < 1.5
    cut = 0.8 * funnel.details["pile_height_m"]
    low = run_experiment(PAPER, "repose", "fast", (("soil_soil.static_friction", 0.3),
                                                   ("experiments.repose.measure.exclude_above", cut)), 1)
    assert low.details["measurement"]["base_z_max"] == cut
    assert low.details["n_spheres_on_pile"] < funnel.details["n_spheres_on_pile"]


def test_the_lab_walls_can_be_the_users_own_meshes(tmp_path):
    # the funnel as a 48-facet mesh in mm (as a lab's CAD file would be) in place of the analytic cone,
    # the base disc as a mesh too: the pour reads within the seed spread of the analytic apparatus
    from dem.walls.stl import write_stl
    from dem.walls.tessellate import disc_triangles, frustum_triangles
    from experiments.config import load_config, resolve

    raw = load_config(PAPER)
    f = raw["experiments"]["repose"]["funnel"]
    cone = frustum_triangles((0, 0, f["outlet_height"]), (0, 0, 1), f["height"], 0.5 * f["outlet_diameter"],
                             0.5 * f["top_diameter"], n_segments=48)
    write_stl(tmp_path / "funnel.stl", cone * 1000.0)  # in mm
    write_stl(tmp_path / "disc.stl", disc_triangles((0, 0, 0), (0, 0, 1), 0.05, n_segments=96))
    base = (("experiments.repose.base", {"radius": 0.05}),)
    meshes = base + (("experiments.repose.funnel.stl", {"file": str(tmp_path / "funnel.stl"), "scale": 0.001}),
                     ("experiments.repose.base.stl", {"file": str(tmp_path / "disc.stl")}))
    analytic = run_experiment(PAPER, "repose", "fast", base, 1)
    mesh = run_experiment(PAPER, "repose", "fast", meshes, 1)
    assert abs(mesh.value - analytic.value) < 3.0, (mesh.value, analytic.value)
    assert mesh.config_hash != analytic.config_hash
    # a changed mesh file is another run (its contents are in the key), a missing one is named
    h1 = resolve(raw, "repose", "fast", meshes).config_hash
    write_stl(tmp_path / "disc.stl", disc_triangles((0, 0, 0), (0, 0, 1), 0.05, n_segments=64))
    assert resolve(raw, "repose", "fast", meshes).config_hash != h1
    from core.errors import ConfigError

    gone = base + (("experiments.repose.base.stl", {"file": str(tmp_path / "none.stl")}),)
    with pytest.raises(ConfigError, match=r"experiments.repose.base.stl.file: STL file not found"):
        run_experiment(PAPER, "repose", "fast", gone, 1)
