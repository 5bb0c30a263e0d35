"""The MJCF export and the closed-loop MuJoCo run (the real MuJoCo, extra `mujoco`).

The agreement test is an independent check of cpgwalk's multibody dynamics: without gravity and
ground, the same CPG driving the joints from rest, MuJoCo's θ₁(t) and cpgwalk's must agree and the
centre of mass must stay put in both."""

from __future__ import annotations

import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from cpgwalk import load_config, simulate
from cpgwalk import mujoco as cm
from cpgwalk.cli.main import main
from cpgwalk.cpg import networks
from cpgwalk.errors import ConfigError


def test_export_loads_with_the_configs_mass_ranges_friction_and_slope(tmp_path):
    cfg = load_config(overrides={"terrain.slope": 3.0, "ground.mu": 0.7, "body.m2": 0.05})
    model = mujoco.MjModel.from_xml_string(cm.to_mjcf(cfg))
    b = cfg.body
    assert model.body_subtreemass[1] == pytest.approx(b.m + 2 * (b.m1 + b.m2), rel=1e-12)
    for side in ("r", "l"):
        hip = model.joint(f"hip_{side}")
        knee = model.joint(f"knee_{side}")
        np.testing.assert_allclose(hip.range, np.array(b.hip_range) - math.pi, rtol=0, atol=1e-12)
        np.testing.assert_allclose(knee.range, b.knee_range, rtol=0, atol=1e-12)
        assert model.geom(f"foot_{side}").friction[0] == pytest.approx(0.7)
        # the speed servos: clipped at omega_max
        np.testing.assert_allclose(model.actuator(f"hip_{side}_speed").ctrlrange, [-b.omega_max, b.omega_max])
    # the ground plane's normal tilts back by the slope: uphill ahead
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    normal = data.geom("ground").xmat.reshape(3, 3)[:, 2]
    np.testing.assert_allclose(normal, [-math.sin(math.radians(3.0)), 0.0, math.cos(math.radians(3.0))],
                               atol=1e-12)
    # thigh and shank rods: m l^2 / 12 about their centres
    assert model.body("shank_r").inertia[0] == pytest.approx(b.m2 * b.l2 ** 2 / 12)


def test_a_ground_of_ramps_is_the_kernels_profile_in_mujoco():
    """Ramps export as a box under each straight piece: rays cast down in MuJoCo hit the kernels' own p(x)
    (`evaluation.pack.ground_profile`) along the course, kinks included; a walker placed on it starts at its
    height over the ground and runs."""
    from cpgwalk.evaluation.courses import random_courses
    from cpgwalk.evaluation.pack import ground_profile
    course = random_courses()[0]
    cfg = load_config(overrides={"evaluation.duration": 0.5})
    cfg = cfg.replace(terrain=course.terrain(cfg.start.hip_x))
    model = mujoco.MjModel.from_xml_string(cm.to_mjcf(cfg))
    data = mujoco.MjData(model)
    data.qpos[0] = 150.0  # the walker out of the rays' way
    mujoco.mj_forward(model, data)
    xs = cfg.start.hip_x + np.concatenate([np.linspace(-1.0, 6.0, 141), np.array(course.changes)])
    geomid = np.zeros(1, dtype=np.int32)
    hits = []
    for x in xs:
        depth = mujoco.mj_ray(model, data, np.array([x, 0.0, 5.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
        hits.append(5.0 - depth)
    np.testing.assert_allclose(hits, ground_profile(cfg, xs), atol=1e-9)
    r = cm.run(networks.original_best(), cfg, record_every=10)
    assert r.data["hip_y"][0] == pytest.approx(float(ground_profile(cfg, np.array([cfg.start.hip_x]))[0])
                                               + cfg.start.hip_height, abs=1e-9)
    assert np.all(np.isfinite(r.hip_x))


def test_export_cli_writes_the_file_and_refuses_terrain_it_cannot_export(tmp_path, capsys):
    out = tmp_path / "walker.xml"
    assert main(["export", "mjcf", "--out", str(out), "--set", "ground.mu=0.9"]) == 0
    mujoco.MjModel.from_xml_path(str(out))
    assert main(["export", "mjcf", "--out", str(tmp_path / "x.xml"), "--set", "terrain.fourier_a=[0.01]",
                 "--set", "terrain.fourier_b=[0.0]"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Fourier" in err[0]
    assert not (tmp_path / "x.xml").exists()


def _free_space(duration: float, link1_inertia: float = 0.0):
    return load_config(overrides={"body.g": 0.0, "start.hold": 0.0, "start.hip_height": 100.0,
                                  "evaluation.duration": duration, "body.link1_inertia": link1_inertia})


@pytest.mark.parametrize("link1_inertia", [0.0, 2e-3])
def test_without_gravity_and_ground_mujoco_and_cpgwalk_turn_link1_alike(link1_inertia):
    cfg = _free_space(2.0, link1_inertia)
    net = networks.original_best()
    # MuJoCo's Link 1 is at least a solid sphere (mjcf.link1_inertia): cpgwalk is given the same body
    ours = simulate(net, cfg.replace(body={"link1_inertia": cm.link1_inertia(cfg)}), record_every=10)
    theirs = cm.run(net, cfg, timestep=1e-4, record_every=1, gravity=False, ground=False)
    assert not ours.fell and not theirs.fell
    np.testing.assert_allclose(theirs.t, ours.t, atol=1e-9)
    assert np.ptp(ours.theta1) > 0.03  # the legs' swing does turn Link 1 (less with its own inertia)
    assert np.abs(theirs.theta1 - ours.theta1).max() < 1e-4
    # the servos follow the commanded joints closely (transients where a command jumps)
    for joint in ("hip_right", "hip_left", "knee_right", "knee_left"):
        assert np.abs(getattr(theirs, joint) - getattr(ours, joint)).max() < 5e-3
    # no external force: the centre of mass stays put in both
    for r in (ours, theirs):
        assert np.hypot(r.com_x - r.com_x[0], r.com_y - r.com_y[0]).max() < 1e-4
    assert np.abs(ours.momentum_x).max() == 0 and np.abs(ours.angular_momentum).max() == 0


def test_the_hold_releases_the_body_at_rest():
    cfg = load_config()
    engine = cm.load(cfg)
    engine.data.qvel[3:] = [2.0, -1.0, 3.0, 0.5]  # joints moving
    cm.replay.release_at_rest(engine)
    np.testing.assert_allclose(cm.momentum(engine), 0.0, atol=1e-12)


def test_a_gait_in_mujoco_returns_simulates_channels_and_a_fall_is_a_result():
    cfg = load_config(overrides={"evaluation.duration": 1.0})
    r = cm.run(networks.original_best(), cfg)
    ours = simulate(networks.original_best(), cfg, record_every=10)
    assert set(r.data) == set(ours.data)
    assert r.t[0] == 0.0 and r.hip_y[0] == pytest.approx(cfg.start.hip_height)
    # held for 0.2 s: the hip does not move
    held = r.t <= cfg.start.hold
    assert np.ptp(r.hip_x[held]) == 0 and np.ptp(r.hip_y[held]) == 0
    assert r.fitness == pytest.approx(r.hip_x[-1] - r.hip_x[0])
    assert np.isfinite(r.fitness)


def test_run_refuses_a_timestep_that_is_not_a_multiple_of_dt():
    with pytest.raises(ConfigError, match="timestep"):
        cm.run(networks.original_best(), load_config(), timestep=1.5e-5)


def test_mujoco_cli_prints_both_models_and_writes_a_video(tmp_path):
    video = tmp_path / "walk.mp4"
    proc = subprocess.run([sys.executable, "-m", "cpgwalk", "mujoco", "--network", "original-best",
                           "--preset", "original", "--duration", "1", "--video", str(video),
                           "--save", str(tmp_path / "walk.csv")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "cpgwalk's own model" in proc.stdout and "stance slip" in proc.stdout
    assert video.stat().st_size > 1000
    # the video has frames: ffmpeg decodes it
    probe = subprocess.run(["ffmpeg", "-v", "error", "-i", str(video), "-f", "null", "-"], capture_output=True)
    assert probe.returncode == 0
    assert (tmp_path / "walk.csv").read_text().startswith("t,hip_x")


def test_an_unusable_renderer_setting_is_one_line_and_writes_nothing(tmp_path):
    import os
    video = tmp_path / "walk.mp4"
    proc = subprocess.run([sys.executable, "-m", "cpgwalk", "mujoco", "--network", "original-best", "--duration",
                           "0.2", "--video", str(video)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MUJOCO_GL": "nonsense"})
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "MUJOCO_GL" in lines[0]
    assert not video.exists()


def test_a_policy_modulates_the_cpg_in_mujoco_as_in_the_cpg_rl_environment(tmp_path, capsys):
    # free space again, the CPG modulated by a constant action (every kind of modulation at once): MuJoCo's
    # host CPG and the compiled environment's are separate implementations and must turn Link 1 alike
    from cpgwalk.envs.cpg_rl import FiveLinkCpgEnv
    from cpgwalk.envs.policy import MlpPolicy, policy_rollout
    cfg = _free_space(2.0)
    action = np.array([0.4, -0.3, 0.2, 0.1, 0.5, 0.5, -0.4, 0.2, 0.3, -0.2, 0.1, 0.4])
    constant = MlpPolicy([(np.zeros((12, 25)), action)], meta={"control_hz": 100.0})
    net = networks.original_best()
    ours = policy_rollout(constant, FiveLinkCpgEnv(network=net, config=cfg.replace(
        body={"link1_inertia": cm.link1_inertia(cfg)})), record_every=10)
    theirs = cm.run(net, cfg, timestep=1e-4, record_every=1, gravity=False, ground=False, policy=constant)
    alone = cm.run(net, cfg, timestep=1e-4, record_every=1, gravity=False, ground=False)
    assert not ours.fell and not theirs.fell
    # the output offsets make the joints faster than the genome alone's, and the servos lag them more:
    # 5e-4 rad, against the unmodulated 1e-4, still 200 times below what the modulation changes (0.3 rad)
    assert np.abs(theirs.theta1 - ours.theta1).max() < 5e-4
    assert np.abs(theirs.theta1 - alone.theta1).max() > 0.1
    for joint in ("hip_right", "hip_left", "knee_right", "knee_left"):
        assert np.abs(getattr(theirs, joint) - getattr(ours, joint)).max() < 5e-3
        assert np.abs(getattr(theirs, joint) - getattr(alone, joint)).max() > 0.1
    # a zero policy is the genome alone, to the bit
    zero = MlpPolicy([(np.zeros((12, 25)), np.zeros(12))])
    unmodulated = cm.run(net, cfg, timestep=1e-4, record_every=1, gravity=False, ground=False, policy=zero)
    for name in alone.data:
        np.testing.assert_array_equal(unmodulated.data[name], alone.data[name])
    constant.save(tmp_path / "constant.npz")
    assert main(["mujoco", "--network", "original-best", "--preset", "original", "--duration", "0.5",
                 "--policy", str(tmp_path / "constant.npz")]) == 0
    assert "with the policy" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="control_hz"):
        cm.run(net, cfg, timestep=1e-4, policy=zero, control_hz=300.0)
