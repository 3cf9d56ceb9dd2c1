"""The LIGGGHTS back end (experiments.engines.liggghts): the deck written from a test's config, what
it refuses, and a tiny LIGGGHTS run read by the repose test's own procedure."""

import math
import os
import shutil

import numpy as np
import pytest

from core.errors import ConfigError
from experiments import get_experiment
from experiments.config import load_config, resolve
from experiments.engines.liggghts import deck, read_dump, seeds_for
from experiments.run import run_experiment
from helpers.paths import ROOT

PILE = os.path.join(ROOT, "configs", "liggghts_pile.yaml")
PAPER = os.path.join(ROOT, "configs", "paper.yaml")
SLIDING = os.path.join(ROOT, "configs", "liggghts_sliding.yaml")
HAVE_LIGGGHTS = shutil.which("liggghts") is not None
NO_LIGGGHTS = ("LIGGGHTS is not installed (Debian/Ubuntu: apt-get install liggghts openmpi-bin; .ci/run installs it "
               "as root): the tiny LIGGGHTS runs are skipped")


def pile_raw(**sets):
    raw = load_config(PILE)
    raw["engine"] = {"kind": "liggghts"}
    return raw


def built(raw, preset=None, sets=()):
    exp = get_experiment("repose")
    cfg = resolve(raw, "repose", preset, tuple(sets), exp.Settings)
    return cfg, exp.build(cfg, 1).prepare()


def test_the_deck_states_the_configs_contact_model_materials_walls_and_insertion():
    raw = pile_raw()
    raw["interactions"]["soil_soil"]["cohesion"] = 1000.0
    cfg, sim = built(raw)
    d = deck(cfg, sim, cfg.settings.settle, seed=3)
    lines = d.text.splitlines()
    # soil is type 1, steel type 2; Y = 2 G (1 + nu)
    assert d.types == {"soil": 1, "steel": 2}
    assert "fix m1 all property/global youngsModulus peratomtype 272000000 2.10002e+11" in lines
    assert "fix m2 all property/global poissonsRatio peratomtype 0.36 0.3" in lines
    # pair matrices in type order (steel-steel never touches: a filler value)
    assert any(ln.startswith("fix m4 all property/global coefficientFriction peratomtypepair 2 0.5 0.5 0.5 ") for ln in lines)
    assert any(ln.startswith("fix m7 all property/global cohesionEnergyDensity peratomtypepair 2 1000 0 0 ")
               for ln in lines)
    gran = "model hertz tangential history cohesion sjkr rolling_friction cdt"
    assert f"pair_style gran {gran}" in lines
    assert f"fix walls all wall/gran {gran} mesh n_meshes 2 meshes w0 w1" in lines
    assert "fix w1 all mesh/surface file wall_1_funnel.stl type 2" in lines
    assert d.meshes["wall_0_plate.stl"].shape == (2, 3, 3)  # the plate: one rectangle
    assert d.meshes["wall_1_funnel.stl"].shape == (192, 3, 3)  # the cone: 96 segments
    assert "timestep 5.9e-06" in lines and "hard_particles yes" in lines
    assert "region insreg cylinder z 0 0 0.028 0.14 0.158 units box" in lines
    ins = next(ln for ln in lines if ln.startswith("fix ins all insert/rate/region"))
    # 3000 spheres (0.12566371 kg of 4.18879e-5 kg each) at 6000 a second, in batches every 500 steps
    assert "nparticles 3000 particlerate 5999.99994" in ins and " insert_every 500 " in ins
    assert "maxattempt 1000" in ins and "vel constant 0 0 -0.5" in ins
    assert f"seed {seeds_for(3, 3)[0]}" in ins and " start " not in ins and d.n_particles == 3000
    # the settling rule: a check every 0.05 s (8475 steps), 'done' when LIGGGHTS' own count reaches
    # 3000, met min_time (0 here) after that, at most max_time / 0.05 = 30 checks
    assert "thermo 8475" in lines and "variable k loop 30" in lines
    assert 'variable met equal "v_sdone >= 0 && step >= v_sdone + 0 && v_kepp < 1e-15"' in lines
    assert any(ln.strip().startswith('if "${sdone} < 0 && ${nins} >= 3000"') for ln in lines)
    seeds = seeds_for(3, 5)
    assert len(set(seeds)) == 5 and all(10000 < s < 2 ** 31 for s in seeds)
    assert all(s < 2 ** 31 for s in seeds_for(10 ** 9, 3))


def test_what_liggghts_cannot_express_is_refused_by_name():
    raw = load_config(PAPER)
    raw["engine"] = {"kind": "liggghts"}
    cfg, sim = built(raw, "fast")
    with pytest.raises(ConfigError, match="contact.rolling: 'type_a' cannot be expressed"):
        deck(cfg, sim, cfg.settings.settle, 1)
    raw["contact"]["rolling"] = "cdt"
    cfg, sim = built(raw, "fast")
    with pytest.raises(ConfigError, match="templates.dual_sphere: a clump of 2 spheres"):
        deck(cfg, sim, cfg.settings.settle, 1)
    raw = pile_raw()
    raw["interactions"]["soil_steel"]["surface_energy"] = 0.1
    cfg, sim = built(raw)
    with pytest.raises(ConfigError, match="interactions.soil_steel.surface_energy"):
        deck(cfg, sim, cfg.settings.settle, 1)
    raw = pile_raw()
    raw["experiments"]["repose"]["settle"]["region"] = "on_base"
    cfg, sim = built(raw)
    with pytest.raises(ConfigError, match="settle.region"):
        deck(cfg, sim, cfg.settings.settle, 1)
    raw = load_config(PAPER)
    raw["engine"] = {"kind": "liggghts"}
    with pytest.raises(ConfigError, match="the draft test has no LIGGGHTS deck yet; allowed: repose, sliding"):
        run_experiment(raw, "draft", "fast", (), seed=1)
    # the sliding test: the two-speed tilt, a ramp of the rate, the mean
    for key, value, match in [("tilt.fast_speed_deg_s", 40.0, "tilt.fast_speed_deg_s: 40.0 cannot be expressed"),
                              ("tilt.acceleration_deg_s2", 400.0, "tilt.acceleration_deg_s2: 400.0 cannot be"),
                              ("measure.statistic", "mean", "measure.statistic: 'mean' cannot be expressed")]:
        raw = load_config(SLIDING)
        raw["engine"] = {"kind": "liggghts"}
        with pytest.raises(ConfigError, match=match):
            run_experiment(raw, "sliding", None, ((f"experiments.sliding.{key}", value),), seed=1)


def test_read_dump_takes_the_last_frame(tmp_path):
    frame = "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id x z\n{}\n"
    (tmp_path / "d.dump").write_text(frame.format(0, 1, "1 0.1 0.2") + frame.format(10, 2, "1 0.3 0.4\n2 0.5 0.6"))
    cols = read_dump(tmp_path / "d.dump")
    assert list(cols) == ["id", "x", "z"] and np.allclose(cols["z"], [0.4, 0.6])


@pytest.mark.skipif(not HAVE_LIGGGHTS, reason=NO_LIGGGHTS)
def test_a_tiny_pile_poured_by_liggghts_is_read_by_the_repose_procedure(tmp_path):
    sets = [("experiments.repose.sample.mass", 0.05), ("experiments.repose.settle.max_time", 0.6),
            ("experiments.repose.settle.ke_per_particle", 1e-6)]
    res = run_experiment(pile_raw(), "repose", None, sets, seed=1, out=tmp_path)
    eng = res.details["engine"]
    assert eng["kind"] == "liggghts" and "LIGGGHTS-PUBLIC 3.8" in eng["version"]
    assert 5.0 < res.value < 40.0 and len(res.details["angles_deg"]) == 4
    # everything LIGGGHTS inserted stayed on the plate or fell off it; the pile holds ~1190 spheres
    assert res.details["mass_inserted_kg"] == pytest.approx(0.05, rel=0.02)
    assert 0.9 * 0.05 < res.details["mass_remaining_kg"] <= res.details["mass_inserted_kg"] + 1e-12
    assert (tmp_path / "liggghts" / "in.surrogate_cal").is_file() and (tmp_path / "repose_side_view.png").is_file()
    # the same seed gives the same pile (LIGGGHTS is deterministic on one rank)
    again = run_experiment(pile_raw(), "repose", None, sets, seed=1)
    assert again.value == res.value


def test_the_engine_flag_picks_the_back_end_on_the_command_line(capsys):
    from surrogate_cal.cli import main

    assert main(["experiment", "repose", "--config", PAPER, "--preset", "fast", "--engine", "liggghts"]) == 2
    err = capsys.readouterr().err
    assert "engine.kind liggghts: contact.rolling: 'type_a' cannot be expressed" in err and "fix: contact.rolling: cdt" in err


def test_the_sliding_deck_tilts_the_plate_about_its_hinge_and_decides_on_the_median():
    from experiments.engines.liggghts_sliding import tilt_tail

    raw = load_config(SLIDING)
    exp = get_experiment("sliding")
    cfg = resolve(raw, "sliding", None, (), exp.Settings)
    sim = exp.build(cfg, 1).prepare()
    lines = deck(cfg, sim, cfg.settings.settle, 1, tilt_tail(cfg, 0.002)).text.splitlines()
    # 5 deg/s about the lower edge (x = -0.125 m), the +x end up: axis -y, one turn in 72 s
    assert "fix tilt all move/mesh mesh w0 rotate origin -0.125 0 0 axis 0 -1 0 period 72.0" in lines
    # a sample every 0.1 deg: 0.02 s = 852 steps of 2.347e-5 s; 45 deg = 450 samples and 56 steps
    assert "thermo 852" in lines and "dump dtilt all custom 852 tilt.dump id x y z" in lines
    assert "variable j loop 450" in lines and "run 56 post no" in lines
    assert "variable mv atom v_ma*(v_dl>0.002)" in lines and "fix x0 all store/state 0 v_xl" in lines
    assert 'variable stop equal "v_cross >= 0 && v_thd >= v_cross + 0.199999999"' in lines
    # lost particles are not counted by the deck (the read-out keeps their last displacement) and
    # are no error: a new thermo_style resets thermo_modify
    assert "variable moved equal c_cmv/v_M0" in lines
    k = lines.index("thermo_style custom step time atoms ke c_rke c_cmv c_cma cpu")
    assert lines[k + 1] == "thermo_modify lost ignore norm no"
    assert lines[lines.index("label done") + 1] == "unfix ins"  # nothing inserted during the tilt
    # the last part sample (56 steps to 45 deg) is dumped too
    assert lines[lines.index("run 56 post no") + 4:][:3] == ["undump dtilt", "dump dend all custom 1 tilt_end.dump id x y z",
                                                            'dump_modify dend format "%d %.12g %.12g %.12g"']
    # the settling comes first, the tilt after it
    assert lines.index("label done") < lines.index("variable S0 equal ${s}") < lines.index("label tilted")


def one_sphere_on_the_plate(engine: str, mu: float = 0.3) -> dict:
    """One sphere (r 2.5 mm) on the plate, held from rolling by an elastic-plastic rolling spring
    (type C / epsd, mu_r 0.6 > mu): it slides at atan(mu)."""
    raw = load_config(SLIDING)
    raw["engine"] = {"kind": engine}
    raw["contact"]["rolling"] = "type_c"
    raw["interactions"]["soil_steel"].update(static_friction=mu, rolling_friction=0.6, rolling_damping=0.3)
    raw["experiments"]["sliding"].update(
        sample={"mass": None, "count": 1, "random_orientation": False},
        deposit={"size": [0.01, 0.01], "bottom_height": 0.0, "height": 0.006, "rate": None},
        settle={"ke_per_particle": 1e-12, "check_interval": 0.05, "min_time": 0.1, "max_time": 1.0},
        measure={"threshold": 0.0002, "sample_every_deg": 0.05, "stop_after_deg": 0.2})
    return raw


def coulomb_lag_deg(distance: float, mu: float, rate_deg_s: float) -> float:
    """How far (deg) a plate tilting at ``rate_deg_s`` turns past atan(mu) while a Coulomb block
    (static = kinetic friction) slides ``distance`` m: s = g sqrt(1 + mu^2) omega t^3 / 6."""
    omega = math.radians(rate_deg_s)
    return rate_deg_s * (6.0 * distance / (9.81 * math.sqrt(1.0 + mu * mu) * omega)) ** (1.0 / 3.0)


def test_one_sphere_slides_at_atan_mu_on_our_engine():
    res = run_experiment(one_sphere_on_the_plate("dem"), "sliding", None, (), seed=1)
    expected = math.degrees(math.atan(0.3)) + coulomb_lag_deg(0.0002, 0.3, 5.0)  # 16.70 + 0.55
    assert res.details["n_particles"] == 1 and res.value == pytest.approx(expected, abs=0.1)


@pytest.mark.skipif(not HAVE_LIGGGHTS, reason=NO_LIGGGHTS)
def test_one_sphere_slides_at_atan_mu_on_liggghts_after_rolling_back_with_the_plate():
    """LIGGGHTS' epsd resists a sphere's own spin at a wall (its mesh walls have no angular velocity
    in the rolling model; our type C takes the rotation relative to the wall): the sphere keeps its
    orientation while the plate turns under it and rolls back R theta up the slope before it
    slides, so it must slide R atan(mu) further to pass the threshold (docs/engines.md)."""
    res = run_experiment(one_sphere_on_the_plate("liggghts"), "sliding", None, (), seed=1)
    theta0 = math.atan(0.3)
    a, d = np.asarray(res.details["plate_angle_deg"]), np.asarray(res.details["displacement_m"])
    before = a < math.degrees(theta0) - 1.0
    assert np.allclose(d[before], -0.0025 * np.radians(a[before]), atol=2e-5)  # -R theta: rolled back
    expected = math.degrees(theta0) + coulomb_lag_deg(0.0002 + 0.0025 * theta0, 0.3, 5.0)  # 16.70 + 0.92
    assert res.details["n_particles"] == 1 and res.value == pytest.approx(expected, abs=0.1)
    assert res.details["engine"]["deck_crossing_deg"] == pytest.approx(res.value, abs=0.05 + 1e-9)


def test_another_liggghts_build_keys_its_runs_apart(tmp_path):
    """The LIGGGHTS version line is part of a run's config hash: runs of another build are new runs;
    the same build under another path keeps the key (the executable's path is not part of it)."""
    def fake(name, line):
        exe = tmp_path / name
        exe.write_text(f"#!/bin/sh\necho '{line}'\n")
        exe.chmod(0o755)
        return str(exe)

    exp = get_experiment("repose")

    def key(executable):
        raw = pile_raw()
        raw["engine"]["executable"] = executable
        return resolve(raw, "repose", None, (), exp.Settings).config_hash

    v38 = "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2022-01-26)"
    a, b = fake("a", v38), fake("b", v38)
    c = fake("c", "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.7.0, compiled 2017-11-02)")
    assert key(a) == key(b) != key(c)
    # without the version no key: a clear error instead of keys that find no stored run
    with pytest.raises(ConfigError, match=r"engine.executable: '.*missing' is not on PATH.*fix: install LIGGGHTS"):
        key(str(tmp_path / "missing"))
    with pytest.raises(ConfigError, match="printed no 'LIGGGHTS \\(Version"):
        key(fake("d", "hello"))


def test_the_tilts_dumps_are_read_as_our_engine_reads_its_samples(tmp_path):
    """read_tilt: the plate frame at each dump's step, particles by id in any order, a frame written
    twice counted once, a particle lost from the domain keeping its last displacement, the last
    part sample from its own file; the read-out the lower mass-weighted median."""
    from experiments.engines.liggghts_sliding import read_tilt
    from experiments.setup import SettleOutcome

    raw = load_config(SLIDING)
    exp = get_experiment("sliding")
    cfg = resolve(raw, "sliding", None, (), exp.Settings)
    dt, hx = 1e-3, -0.125  # 5 deg/s: a step turns the plate 0.005 deg
    theta = lambda step: math.radians(5.0 * (step - 100) * dt)  # noqa: E731

    def frame(step, rows, cols="id x y z"):
        body = "\n".join(" ".join(f"{v!r}" for v in r) for r in rows)
        return (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(rows)}\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n"
                f"0 1\nITEM: ATOMS {cols}\n{body}\n")

    def on_plate(step, ident, along, height=0.0025):  # a particle at `along` m from the hinge, R above the plate
        t = theta(step)
        return (ident, hx + along * math.cos(t) - height * math.sin(t), 0.0, along * math.sin(t) + height * math.cos(t))

    start = {1: 0.10, 2: 0.12, 3: 0.14}
    masses = {1: 1.0, 2: 1.0, 3: 2.0}
    (tmp_path / "settled.dump").write_text(frame(100, [(i, 1, hx + x, 0.0, 0.0025, 0, 0, 0, 0.0025, masses[i])
                                                       for i, x in start.items()], "id type x y z vx vy vz radius mass"))
    moved = {120: {1: 0.004, 2: 0.0, 3: 0.001}, 140: {2: 0.0, 3: 0.003}}
    f120 = frame(120, [on_plate(120, i, start[i] - moved[120][i]) for i in (3, 1, 2)])
    f140 = frame(140, [on_plate(140, i, start[i] - moved[140][i]) for i in (2, 3)])  # 1 was lost after 120...
    (tmp_path / "tilt.dump").write_text(f120 + f120 + f140)  # (a frame written twice)
    (tmp_path / "tilt_end.dump").write_text(frame(150, [on_plate(150, 3, start[3] - 0.005)]))
    settle = SettleOutcome(True, 0.1, 1e-9, ())
    series, step0 = read_tilt(tmp_path, cfg, dt, 0.002, settle, 4.0)
    assert step0 == 100 and series.n_particles == 3 and series.mass == 4.0
    assert np.allclose(series.angles, [0.0, 0.1, 0.2, 0.25])
    # the lower weighted median of (1: d1, 2: d2, 3 (mass 2): d3): half of the mass 4 at or below it
    # 120: (4, 0, 1 mm) -> 1 mm; 140: 1 lost, keeping 4 mm, (4, 0, 3) -> 3 mm; 150: 2 absent, keeping
    # 0, (4, 0, 5) -> 4 mm
    assert np.allclose(series.disp, [0.0, 0.001, 0.003, 0.004], atol=1e-9)
    moved2 = frame(160, [on_plate(160, 2, start[2] - 0.006), on_plate(160, 3, start[3] - 0.006)])
    (tmp_path / "tilt_end.dump").write_text(moved2)
    series, _ = read_tilt(tmp_path, cfg, dt, 0.002, settle, 4.0)
    # 160: 1 keeps 4 mm (lost), 2 and 3 at 6 mm: the median 6 mm
    assert np.allclose(series.angles, [0.0, 0.1, 0.2, 0.3]) and series.disp[-1] == pytest.approx(0.006, abs=1e-9)


@pytest.mark.skipif(not HAVE_LIGGGHTS, reason=NO_LIGGGHTS)
def test_a_sphere_that_slides_off_the_plate_and_leaves_the_domain_ends_no_liggghts_run():
    """Tilted on for 8 deg past the crossing, the sphere slides off the plate's lower edge and falls
    out of the domain: LIGGGHTS goes on (lost atoms are ignored), the read-out keeps the sphere's last
    displacement, the angle is the one read before."""
    raw = one_sphere_on_the_plate("liggghts")
    raw["experiments"]["sliding"]["measure"]["stop_after_deg"] = 8.0
    res = run_experiment(raw, "sliding", None, (), seed=1)
    d = np.asarray(res.details["displacement_m"])
    assert d.max() > 0.125 and d[-1] == d.max()  # past the lower edge (0.125 m from the centre), then gone
    assert res.value == pytest.approx(17.669, abs=0.01)
