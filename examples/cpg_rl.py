"""CPG-RL: a PPO policy (stable-baselines3) that modulates an evolved CPG, against the genome alone.

    pip install -e ".[rl,mujoco]"
    python examples/cpg_rl.py --network tests/data/robust-study-seed0-best.json --steps 500000 \
        --compare --out study/cpg_rl

Trains on `cpgwalk/FiveLinkCPG-v0` with slope, push and start randomised every episode, starting from
the genome's own gait (a zero action; the policy's initial mean is near zero and its spread small),
exports the actor to a policy file (`cpgwalk.envs.policy`, checked against SB3's deterministic
predict), and measures policy and genome alone on the robust-walking target's battery
(`vary.battery = "target"`: slopes -5..+5 deg, pushes of +-0.05 N s at four phases, the start's
ends) and on --episodes episodes under conditions drawn from the training ranges, at the fine step,
each walked when it ends without a fall >= 0.5 m on. --compare: the same battery for PPO on
FiveLink-v0 (the joints driven directly) with as many actions, for CMA-ES from scratch with as many
physics steps, and the genome with and without the policy in MuJoCo. Writes results.json,
curve.csv (the learning curve) and policy.npz into --out. docs/howto/gym.md, "CPG-RL".
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from cpgwalk.core.layout import BODY_FIELDS
from cpgwalk.envs import CPG_ENV_ID, FiveLinkCpgEnv
from cpgwalk.envs.policy import from_sb3, policy_episode
from cpgwalk.evaluation.vary import WALKED, validation_conditions

FIVE_LINK_HIP_X = BODY_FIELDS.index("hip_x")  # in FiveLink-v0's state (S_BODY = 0)
TRAIN_VARY = {"slope": [-5.0, 5.0], "push_impulse": [-0.05, 0.05], "push_time": [1.0, 3.0], "hold": [0.1, 0.4],
              "hip_height": [0.2, 0.215]}


def battery(env: FiveLinkCpgEnv, policy) -> list[dict]:
    """Each condition of the target's battery for `env`'s genome under `policy`: distance (m), fell, walked."""
    return battery_of(lambda conditions, _: policy_episode(policy, env, seed=0, options={"conditions": conditions})[:2],
                      env.config)


def drawn_episodes(env: FiveLinkCpgEnv, policy, episodes: int) -> dict:
    """`episodes` episodes under conditions drawn from the training ranges (seeds 1000 + i, the same
    for every policy): mean distance (m), falls."""
    runs = [policy_episode(policy, env, seed=1000 + i) for i in range(episodes)]
    return {"episodes": episodes, "mean_distance": float(np.mean([r[0] for r in runs])),
            "falls": sum(r[1] for r in runs), "walked": sum(not r[1] and r[0] >= WALKED for r in runs)}


def battery_of(run_condition, fine_config) -> list[dict]:
    """The target's battery for a controller known by `run_condition(conditions, the configuration
    under them) -> (distance, fell)`."""
    cfg = fine_config.replace(vary={**TRAIN_VARY, "push_impulse": [], "push_time": [], "conditions": 1,
                                    "battery": "target", "validate": True, "battery_push": 0.05})
    rows = []
    for conditions in validation_conditions(cfg):
        distance, fell = run_condition(conditions, cfg.under_conditions(conditions))
        rows.append({"conditions": conditions, "distance": distance, "fell": fell,
                     "walked": bool(not fell and distance >= WALKED)})
    return rows


def direct_ppo(args, fine_config, steps: int) -> dict:
    """PPO driving the joints directly (`cpgwalk/FiveLink-v0`) on the same preset, time step, control
    rate and number of actions (nominal conditions: FiveLink-v0 draws none), judged alike."""
    import gymnasium
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from cpgwalk.envs import ENV_ID, FiveLinkEnv
    train = fine_config.replace(evaluation={"dt": args.train_dt})
    vec = make_vec_env(lambda: gymnasium.make(ENV_ID, config=train, control_hz=args.control_hz, alive_bonus=0.001),
                       n_envs=args.envs, seed=args.seed)
    model = PPO("MlpPolicy", vec, n_steps=512, batch_size=256, seed=args.seed, verbose=0, device="cpu")
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - start

    def run_condition(_, cfg):
        env = FiveLinkEnv(config=cfg, control_hz=args.control_hz)
        obs, _ = env.reset(seed=0)
        x0 = env.state[FIVE_LINK_HIP_X]
        while True:
            obs, _, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            if terminated or truncated:
                return float(env.state[FIVE_LINK_HIP_X] - x0), bool(terminated)
    rows = battery_of(run_condition, fine_config)
    return {"steps": steps, "wall_s": round(wall, 1), "walked": sum(r["walked"] for r in rows), "of": len(rows),
            "rows": rows}


def evolution_same_steps(args, fine_config, physics_steps: float) -> dict:
    """CMA-ES (population 200, as in examples/rl_vs_evolution.py) from scratch on the same preset and
    time step, nominal conditions, until it has simulated as many physics steps as PPO (whole
    generations: the last one may overshoot), its best judged alike."""
    from rl_vs_evolution import evolution

    from cpgwalk import simulate
    nominal = fine_config.replace(evaluation={"dt": args.train_dt})
    start = time.perf_counter()
    curve, genes = evolution("cmaes", nominal.preset, args.seed, physics_steps, config=nominal)
    wall = time.perf_counter() - start

    def run_condition(_, cfg):
        r = simulate(genes, cfg, record_every=1000)
        return float(r.distance), bool(r.fell)
    rows = battery_of(run_condition, fine_config)
    return {"physics_steps": curve[-1][0], "evaluations": len(curve) * nominal.ga.population,
            "wall_s": round(wall, 1), "walked": sum(r["walked"] for r in rows), "of": len(rows), "rows": rows}


def mujoco_flat(genes, fine_config, policy) -> dict:
    """The genome alone and with the policy on flat ground in MuJoCo (its default servo and step)."""
    from cpgwalk import mujoco as cm
    out = {}
    for name, p in (("genome_alone", None), ("cpg_rl", policy)):
        kwargs = {} if p is None else {"policy": p, "control_hz": p.control_hz, "scales": p.scales}
        r = cm.run(genes, fine_config, **kwargs)
        out[name] = {"distance": float(r.distance), "fell": bool(r.fell), "t_end": float(r.t_end)}
    return out


def plot(folders: list[str], path: str) -> None:
    """The learning curves (curve.csv) of several runs' folders in one figure."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ret, length) = plt.subplots(1, 2, figsize=(9, 3.2), constrained_layout=True)
    for folder in folders:
        data = np.loadtxt(Path(folder) / "curve.csv", delimiter=",", skiprows=1, ndmin=2)
        meta = json.loads((Path(folder) / "results.json").read_text())
        label = f"seed {meta['seed']}, {meta['steps']:,} steps"
        ret.plot(data[:, 0], data[:, 1], label=label)
        length.plot(data[:, 0], data[:, 2] / 100.0, label=label)
    ret.set(xlabel="PPO environment steps", ylabel="mean episode return", title="return (m of progress + bonus)")
    length.set(xlabel="PPO environment steps", ylabel="s", title="mean episode length (of 10 s)")
    ret.legend(fontsize=8)
    fig.savefig(path, dpi=120)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--network", help="a genome file or run directory (e.g. a robust run)")
    p.add_argument("--steps", type=int, default=300_000, help="PPO environment steps (each 1 / control_hz s)")
    p.add_argument("--envs", type=int, default=8, help="environments stepped together")
    p.add_argument("--control-hz", type=float, default=100.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, default=50, help="episodes under drawn conditions to compare on")
    p.add_argument("--plot", nargs="+", metavar="DIR", help="only draw these runs' learning curves into --out "
                   "(a .png)")
    p.add_argument("--compare", action="store_true", help="also train FiveLink-v0's PPO on as many actions, run "
                   "CMA-ES on as many physics steps, and replay both walkers in MuJoCo")
    p.add_argument("--out", default="cpg_rl", help="folder for results.json, curve.csv, policy.npz")
    args = p.parse_args()
    if args.plot:
        plot(args.plot, args.out)
        return
    if not args.network:
        p.error("--network is required")

    import gymnasium
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs = {"network": args.network, "control_hz": args.control_hz, "vary": TRAIN_VARY,
                  "control_weight": 0.001, "alive_bonus": 0.001}
    vec = make_vec_env(lambda: gymnasium.make(CPG_ENV_ID, **env_kwargs), n_envs=args.envs, seed=args.seed)
    model = PPO("MlpPolicy", vec, n_steps=512, batch_size=256, n_epochs=10, learning_rate=3e-4, gamma=0.99,
                gae_lambda=0.95, policy_kwargs={"net_arch": [64, 64], "log_std_init": -2.0}, seed=args.seed,
                verbose=0, device="cpu")
    curve = []

    def log(locals_, _globals) -> bool:
        infos = list(locals_["self"].ep_info_buffer)
        if infos and locals_["self"].num_timesteps % (512 * args.envs) == 0:
            curve.append((locals_["self"].num_timesteps, float(np.mean([i["r"] for i in infos])),
                          float(np.mean([i["l"] for i in infos]))))
        return True

    start = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=log)
    wall = time.perf_counter() - start

    policy = from_sb3(model, {"env": CPG_ENV_ID, **{k: v for k, v in env_kwargs.items() if k != "vary"},
                              "vary": TRAIN_VARY, "trained_steps": args.steps, "seed": args.seed})
    probe = FiveLinkCpgEnv(**env_kwargs)
    observations = np.stack([probe.reset(seed=s)[0] for s in range(8)] +
                            [probe.step(probe.action_space.sample())[0] for _ in range(32)])
    sb3 = model.predict(observations, deterministic=True)[0]
    mismatch = float(np.abs(policy(observations) - np.clip(sb3, -1, 1)).max())
    assert mismatch < 1e-5, f"the exported policy differs from SB3's predict by {mismatch}"
    policy.save(out / "policy.npz")

    # judged at the fine step (evaluation.fine_dt), where a search's numerical error cannot help it
    fine = probe.config.evaluation.fine_dt
    judge = FiveLinkCpgEnv(**{**env_kwargs, "vary": None, "overrides": {"evaluation.dt": fine}})
    alone, trained = battery(judge, None), battery(judge, policy)
    drawn = FiveLinkCpgEnv(**{**env_kwargs, "overrides": {"evaluation.dt": fine}})
    alone_drawn = drawn_episodes(drawn, None, args.episodes)
    trained_drawn = drawn_episodes(drawn, policy, args.episodes)
    results = {"network": args.network, "judged_dt": fine, "steps": args.steps,
               "physics_steps": args.steps * probe.walker.substeps,
               "envs": args.envs, "seed": args.seed, "wall_s": round(wall, 1), "export_mismatch": mismatch,
               "genome_alone": {"walked": sum(r["walked"] for r in alone), "of": len(alone), "rows": alone,
                                "drawn": alone_drawn},
               "cpg_rl": {"walked": sum(r["walked"] for r in trained), "of": len(trained), "rows": trained,
                          "drawn": trained_drawn}}
    if args.compare:
        from cpgwalk.envs.cpg_rl import network_subject
        genes, cfg = network_subject(args.network, None, None, None)
        fine_config = cfg.without_vary().replace(evaluation={"dt": fine})
        args.train_dt = probe.config.evaluation.dt
        results["mujoco_flat"] = mujoco_flat(genes, fine_config, policy)
        results["five_link_ppo"] = direct_ppo(args, fine_config, args.steps)
        results["cmaes_same_physics_steps"] = evolution_same_steps(args, fine_config, results["physics_steps"])
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    with open(out / "curve.csv", "w") as fh:
        fh.write("timesteps,mean_return,mean_episode_steps\n")
        for row in curve:
            fh.write(",".join(f"{v:.6g}" for v in row) + "\n")
    print(f"trained {args.steps} steps ({results['physics_steps']:.3g} physics steps) in {wall:.0f} s")
    for name, rows, d in (("genome alone", alone, alone_drawn), ("CPG-RL", trained, trained_drawn)):
        print(f"{name:13s} battery walked {sum(r['walked'] for r in rows)}/{len(rows)}  "
              + " ".join(f"{r['distance']:.2f}{'F' if r['fell'] else ''}" for r in rows))
        print(f"{'':13s} drawn conditions: {d['walked']}/{d['episodes']} walked, {d['falls']} falls, "
              f"mean {d['mean_distance']:.2f} m")
    if args.compare:
        for name in ("five_link_ppo", "cmaes_same_physics_steps"):
            r = results[name]
            print(f"{name:25s} battery walked {r['walked']}/{r['of']} ({r['wall_s']} s)")
        print("MuJoCo, flat:", results["mujoco_flat"])


if __name__ == "__main__":
    main()
