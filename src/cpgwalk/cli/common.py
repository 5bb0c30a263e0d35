"""What the commands share: the configuration options, the subject of a command (a genome, a run
directory or a built-in network) and how it is resolved, and small formatting and saving helpers."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..config import PRESETS, Config, load_config
from ..errors import ConfigError
from ..files import check_output


def add_config_options(p: argparse.ArgumentParser, duration: bool = True) -> None:
    """--preset, --config, --set, (--duration), --dt and --terrain."""
    p.add_argument("--preset", choices=PRESETS, default=None,
                   help="model preset: paper (multibody, default), original (the original implementation) or "
                        "robust (the robust-walking study's best candidate: docs/howto/robust.md)")
    p.add_argument("--config", metavar="FILE.toml", help="TOML file overriding any value (sections as docs/model.md)")
    p.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                   help="override one value, e.g. --set ground.mu=0.8 (repeatable)")
    if duration:
        p.add_argument("--duration", type=float, help="evaluation length in seconds (evaluation.duration)")
    p.add_argument("--dt", type=float, help="time step in seconds (evaluation.dt)")
    p.add_argument("--terrain", metavar="flat|slope:DEG|FILE.toml",
                   help="ground profile: flat, slope:DEG, or a TOML file with a [terrain] table")


def add_subject(p: argparse.ArgumentParser, duration: bool = True) -> None:
    """GENOME (a genome file or run directory) or --network, and the configuration options."""
    p.add_argument("genome", nargs="?", metavar="GENOME", help="a genome file or a run directory (its "
                   "best.json); a run's config.toml is the base the config options apply to")
    p.add_argument("--genome", dest="genome_option", metavar="GENOME", help=argparse.SUPPRESS)  # an alias
    p.add_argument("--network", choices=("original-best", "paper-table"), help="a built-in network")
    add_config_options(p, duration)


def terrain_overrides(spec: str) -> dict[str, Any]:
    """--terrain flat | slope:DEG | FILE.toml as configuration overrides."""
    if spec == "flat":
        return {"terrain.slope": 0.0}
    if spec.startswith("slope:"):
        try:
            return {"terrain.slope": float(spec.split(":", 1)[1])}
        except ValueError:
            raise ConfigError(f"--terrain {spec!r} is invalid: expected slope:DEGREES, e.g. slope:-3") from None
    from ..files import read_toml
    path = Path(spec)
    if not path.exists():
        raise ConfigError(f"--terrain {spec!r} is invalid: allowed: flat, slope:DEG or an existing TOML file")
    data = read_toml(path, "--terrain")
    table = data.get("terrain", data)
    if not isinstance(table, dict):
        raise ConfigError(f"--terrain file {spec!r} must hold a [terrain] table")
    return {f"terrain.{k}": v for k, v in table.items()}


def resolve_config(args: argparse.Namespace, extra: dict[str, Any] | None = None, base: Config | None = None,
                   preset: str | None = None) -> Config:
    """Preset (or `base`, a run's configuration) -> --config file -> --terrain -> dedicated flags -> --set
    (last wins). `preset`: the preset when --preset is not given (default paper)."""
    overrides: dict[str, Any] = {}
    if getattr(args, "terrain", None):
        overrides.update(terrain_overrides(args.terrain))
    if getattr(args, "duration", None) is not None:
        overrides["evaluation.duration"] = args.duration
    if getattr(args, "dt", None) is not None:
        overrides["evaluation.dt"] = args.dt
    overrides.update(extra or {})
    overrides.update(set_dict(args.set))
    return load_config(args.config, args.preset or preset or "paper", overrides or None, base)


def set_dict(items: list[str]) -> dict[str, Any]:
    """--set SECTION.KEY=VALUE items as overrides."""
    from ..config import parse_override
    return {f"{s}.{k}": v for s, k, v in map(parse_override, items)}


def fmt(x: float, digits: int = 3) -> str:
    """A number with `digits` decimals, or — for none / nan."""
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def add_force_option(p: argparse.ArgumentParser) -> None:
    """--force: a command's output files may replace existing ones (never a run directory's)."""
    p.add_argument("--force", action="store_true", help="replace the output files if they exist")


def check_save(save: str | None, force: bool = False) -> None:
    """--save must end in .csv or .npz, replace no run directory's file, and (force False) no file."""
    if save and not save.endswith((".csv", ".npz")):
        raise ConfigError(f"--save {save!r} is invalid: the file must end in .csv or .npz")
    if save:
        check_output(save, "--save", overwrite=force)


def check_figures(stem: str, force: bool, suffixes: tuple[str, ...] = ("",)) -> None:
    """The figure files STEM{suffix}.png and .pdf a command writes: none may replace a run directory's file,
    nor (force False) an existing file."""
    for suffix in suffixes:
        for ext in (".png", ".pdf"):
            check_output(f"{stem}{suffix}{ext}", "--out", overwrite=force)


def save_rollout(r: Any, path: str) -> None:
    """A recorded trajectory as .npz or .csv (channels of `cpgwalk.core.layout.CHANNELS`), atomically."""
    from ..core.layout import CHANNELS
    from ..files import atomic_write

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            if path.endswith(".npz"):
                np.savez(fh, **r.data)
            else:
                np.savetxt(fh, np.column_stack([r.data[c] for c in CHANNELS]), delimiter=",",
                           header=",".join(CHANNELS), comments="", fmt="%.10g")
    atomic_write(Path(path), write)


def resolve_subject(args: argparse.Namespace, evolved_body: bool = True) -> tuple[Any, Config, str]:
    """(Network or genes, configuration, label) from GENOME / --network and the config options.

    A genome beside a run's config.toml (a run directory or its best.json) is simulated under that
    configuration, with --config, --terrain, --duration, --dt and --set applied on top of it; --preset
    starts from the preset instead. A genome file alone starts from the preset it names. A genome of
    genome.body comes with its evolved body as the configuration's [body] (evolved_body False: the
    configured one)."""
    from ..cpg import networks
    from ..cpg.genome import evolved_config, genome_preset, load_genome
    from ..evolution.rundir import genome_file, load_run_config
    if getattr(args, "network", None) and args.genome:
        raise ConfigError("give either GENOME or --network, not both")
    if args.genome:
        path = genome_file(args.genome)
        base = None
        if not args.preset and (path.parent / "config.toml").exists():
            base = load_run_config(path.parent, check=False)  # resolve_config checks what --set makes of it
        cfg = resolve_config(args, base=base, preset=None if args.preset else genome_preset(path))
        genes = load_genome(path, cfg)
        return genes, evolved_config(genes, cfg) if evolved_body else cfg, str(path)
    name = getattr(args, "network", None) or "original-best"
    cfg = resolve_config(args)
    if cfg.genome.body:
        raise ConfigError("genome.body = true needs a genome with its body genes (GENOME), not a built-in network")
    return networks.by_name(name), cfg, name


def add_policy_option(p: argparse.ArgumentParser, what: str) -> None:
    """--policy FILE.npz: a trained CPG-RL policy beside the subject."""
    p.add_argument("--policy", metavar="FILE.npz", help="a trained CPG-RL policy modulating GENOME's CPG "
                   f"(cpgwalk/FiveLinkCPG-v0, docs/howto/gym.md){what}")


def load_policy(path: str, subject: Any, label: str) -> tuple[Any, Any, str]:
    """(the policy of --policy, its `analysis.gait.Simulator` of `subject` — the policy's shape
    checked —, the label with it) (needs the gym extra)."""
    from ..extras import require
    require("gymnasium", "--policy")
    from ..envs.policy import MlpPolicy, policy_simulator
    policy = MlpPolicy.load(path)
    return policy, policy_simulator(policy, subject), f"{label} with the policy {path}"


def check_timestep(timestep: float) -> None:
    """MuJoCo's --timestep: a finite time > 0."""
    if not (math.isfinite(timestep) and timestep > 0):
        raise ConfigError(f"--timestep {timestep!r} is invalid: must be a finite time > 0 s")


def cell(v: Any) -> str:
    """A table cell: yes/no, a whole number or a number with four decimals."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return fmt(v, 4)
