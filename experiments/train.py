"""``beetle-sim train``: stable-baselines3 agents on the sine-path task, resumable.

Training runs on ``ProtocolEnv`` (``beetle_sim.envs.session``): consecutive trials per beetle with
attenuation carried on, t_update drawn from the paper's three, directions alternating, on the
reduced backend by default and on beetles of population 1 (the sweep and ``evaluate`` use 0).

``DIR`` receives ``config.json`` (the run's typed configuration, hyperparameters included),
``checkpoints/`` (every ``--checkpoint-every`` steps, replay buffers too for SAC and DQN),
``monitor/`` (per-env episode logs), ``tb/`` (TensorBoard), ``eval/`` (periodic deterministic
evaluation on held-out beetles of population 2: ``evaluations.npz``, ``best_model.zip``) and the
final ``model.zip``. Rerunning the same command resumes from the newest checkpoint; a larger
``--timesteps`` trains on; other arguments are refused. A resumed run continues the same
learning but not the same random stream as an uninterrupted one.

``--seeds A..B`` trains once per seed, in parallel on the executor, into ``DIR/seed_S/`` each
(``beetle_sim.experiments.train_seeds``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
import warnings
import zipfile
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import get_type_hints

from beetle_sim import jsonio
from beetle_sim.controllers.policy import ALGORITHMS, META_ENTRY, algorithm_class
from beetle_sim.envs.sine_path import OBSERVATION
from beetle_sim.experiments.options import add_backend, add_profile, add_seed, add_workers, output_folder
from beetle_sim.profiles import DEFAULT_PROFILE, PROFILES


@dataclass(frozen=True)
class PPOConfig:
    """stable-baselines3 PPO; ``n_steps`` per env. Episodes are ~30-120 decisions long."""

    learning_rate: float = 3e-4
    n_steps: int = 512
    batch_size: int = 256
    n_epochs: int = 10
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    net_arch: tuple[int, ...] = (64, 64)


@dataclass(frozen=True)
class A2CConfig:
    learning_rate: float = 7e-4
    n_steps: int = 16
    gamma: float = 0.99
    gae_lambda: float = 1.0
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    net_arch: tuple[int, ...] = (64, 64)


@dataclass(frozen=True)
class SACConfig:
    learning_rate: float = 3e-4
    buffer_size: int = 200_000
    learning_starts: int = 2_000
    batch_size: int = 256
    tau: float = 0.005
    gamma: float = 0.99
    train_freq: int = 1
    gradient_steps: int = 1
    net_arch: tuple[int, ...] = (64, 64)


@dataclass(frozen=True)
class DQNConfig:
    learning_rate: float = 5e-4
    buffer_size: int = 200_000
    learning_starts: int = 2_000
    batch_size: int = 128
    gamma: float = 0.99
    train_freq: int = 4
    gradient_steps: int = 1
    target_update_interval: int = 2_000
    exploration_fraction: float = 0.2
    exploration_final_eps: float = 0.05
    net_arch: tuple[int, ...] = (64, 64)


HYPERPARAMETERS = {"ppo": PPOConfig, "a2c": A2CConfig, "sac": SACConfig, "dqn": DQNConfig}
ACTION_SPACES = {"ppo": ("discrete", "continuous"), "a2c": ("discrete", "continuous"), "sac": ("continuous",)}
ACTION_SPACES["dqn"] = ("discrete",)
OFF_POLICY = ("sac", "dqn")
HYPERPARAMETER_RANGES: dict[str, tuple[float, float]] = {
    "learning_rate": (1e-8, 1.0),
    "n_steps": (2, 1_000_000),
    "batch_size": (2, 1_000_000),  # SB3's PPO needs more than one sample per minibatch
    "n_epochs": (1, 1000),
    "gamma": (0.0, 1.0),
    "gae_lambda": (0.0, 1.0),
    "clip_range": (1e-6, 10.0),
    "ent_coef": (0.0, 10.0),
    "vf_coef": (0.0, 100.0),
    "max_grad_norm": (1e-6, 1e6),
    "buffer_size": (1, 100_000_000),
    "learning_starts": (0, 100_000_000),
    "tau": (1e-6, 1.0),
    "train_freq": (1, 1_000_000),
    "gradient_steps": (1, 10_000),
    "target_update_interval": (1, 100_000_000),
    "exploration_fraction": (0.0, 1.0),
    "exploration_final_eps": (0.0, 1.0),
}
"""What ``--set`` accepts for each hyperparameter (a discount above 1 or a zero rollout is refused)."""


@dataclass(frozen=True)
class TrainConfig:
    algo: str = "ppo"
    action_space: str = ""
    """Empty: the algorithm's first (discrete for PPO, A2C and DQN; continuous for SAC)."""
    timesteps: int = 300_000
    envs: int = 2
    vec: str = "subproc"
    """How the envs run: ``subproc`` (one ProtocolEnv per process; any backend) or ``batched``
    (``BatchedReducedEnv``: all envs stepped together in this process; reduced backend only)."""
    seed: int = 0
    backend: str = "reduced"
    population_seed: int = 1
    eval_population_seed: int = 2
    profile: str = DEFAULT_PROFILE
    """The beetle model trained and evaluated on (``beetle_sim.profiles``)."""
    checkpoint_every: int = 25_000
    eval_every: int = 25_000
    eval_episodes: int = 24
    hyperparameters: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        from beetle_sim.beetle import BACKENDS

        if self.algo not in ALGORITHMS:
            raise ValueError(f"--algo must be one of {', '.join(ALGORITHMS)}, got {self.algo!r}")
        allowed = ACTION_SPACES[self.algo]
        if self.action_space and self.action_space not in allowed:
            raise ValueError(
                f"--action-space for {self.algo} must be one of {', '.join(allowed)}, got {self.action_space!r}"
            )
        if self.backend not in BACKENDS:
            raise ValueError(f"--backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        if self.profile not in PROFILES:
            raise ValueError(f"--profile must be one of {', '.join(PROFILES)}, got {self.profile!r}")
        if self.vec not in ("subproc", "batched"):
            raise ValueError(f"--vec must be 'subproc' or 'batched', got {self.vec!r}")
        if self.vec == "batched" and self.backend != "reduced":
            raise ValueError("--vec batched steps the reduced backend only; use --vec subproc for physics")
        for name, low, high in (
            ("timesteps", 1, 10**9),
            ("envs", 1, 4096),
            ("checkpoint_every", 1, 10**9),
            ("eval_every", 1, 10**9),
            ("eval_episodes", 1, 10_000),
            ("seed", 0, 2**63 - 1),
            ("population_seed", 0, 2**63 - 1),
            ("eval_population_seed", 0, 2**63 - 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                flag = {"population_seed": "population"}.get(name, name).replace("_", "-")
                raise ValueError(f"--{flag} must be an integer in [{low}, {high}], got {value!r}")
        hyper = self.hyper()
        rollout = getattr(hyper, "n_steps", 0) * self.envs
        if hasattr(hyper, "n_steps") and hasattr(hyper, "batch_size") and hyper.batch_size > rollout:
            # SB3 would warn and train on one short minibatch: a setting that does not do what it says.
            raise ValueError(
                f"--set batch_size must be at most n_steps x --envs = {hyper.n_steps} x {self.envs} = {rollout}, "
                f"got {hyper.batch_size}"
            )

    @property
    def actions(self) -> str:
        return self.action_space or ACTION_SPACES[self.algo][0]

    def hyper(self):
        """The algorithm's typed hyperparameters, with this run's overrides."""
        return replace(HYPERPARAMETERS[self.algo](), **self.hyperparameters)

    def identity(self) -> dict:
        """What must match for a rerun to resume this run (everything but the step budget)."""
        data = asdict(self)
        data.pop("timesteps")
        data["action_space"] = self.actions
        data["hyperparameters"] = asdict(self.hyper())
        return data


def parse_overrides(algo: str, items: list[str]) -> dict:
    """``--set name=value`` items, typed by the algorithm's config (``net_arch=128,128``)."""
    if algo not in HYPERPARAMETERS:
        raise ValueError(f"--algo must be one of {', '.join(ALGORITHMS)}, got {algo!r}")
    config = HYPERPARAMETERS[algo]
    types = get_type_hints(config)
    names = [f.name for f in fields(config)]
    out = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or name not in names:
            raise ValueError(f"--set must be NAME=VALUE with NAME one of {', '.join(names)} for {algo}, got {item!r}")
        kind = types[name]
        try:
            if kind is int:
                value = int(text)
            elif kind is float:
                value = float(text)
            else:  # tuple[int, ...]
                value = tuple(int(v) for v in text.split(",") if v)
        except ValueError as err:
            wanted = {int: "an integer", float: "a number"}.get(kind, "comma-separated integers")
            raise ValueError(f"--set {name} must be {wanted}, got {text!r}") from err
        if isinstance(value, tuple) and (not value or min(value) < 1):
            raise ValueError(f"--set {name} must be positive layer widths like 64,64, got {text!r}")
        if isinstance(value, (int, float)):
            low, high = HYPERPARAMETER_RANGES[name]
            if not low <= value <= high:  # also refuses NaN
                raise ValueError(f"--set {name} must be in [{low:g}, {high:g}], got {text!r}")
        out[name] = value
    return out


def algorithm_kwargs(hyper) -> dict:
    kwargs = asdict(hyper)
    kwargs["policy_kwargs"] = {"net_arch": list(kwargs.pop("net_arch"))}
    return kwargs


def make_env_fn(config: TrainConfig, population_seed: int):
    """A picklable env factory (stable-baselines3 builds each vector env's copy from it)."""
    return _EnvFactory(config.actions, config.backend, population_seed, config.profile)


@dataclass(frozen=True)
class _EnvFactory:
    action_type: str
    backend: str
    population_seed: int
    profile: str = DEFAULT_PROFILE

    def __call__(self):
        from beetle_sim.envs.session import ProtocolEnv

        return ProtocolEnv(
            action_type=self.action_type,
            backend=self.backend,
            population_seed=self.population_seed,
            profile=self.profile,
        )


def latest_checkpoint(out: Path, algo: str) -> tuple[Path, int] | None:
    """The newest checkpoint whose archive is whole; newer ones that are not (a crash mid-save of
    an older beetle-sim, a disk filling up) are skipped with a warning."""
    found = []
    for path in (out / "checkpoints").glob(f"{algo}_*_steps.zip"):
        match = re.fullmatch(rf"{algo}_(\d+)_steps\.zip", path.name)
        if match:
            found.append((path, int(match.group(1))))
    for path, steps in sorted(found, key=lambda item: -item[1]):
        try:
            with zipfile.ZipFile(path) as archive:
                # A cut archive can still open as the torch zip nested inside it: require SB3's entries.
                if {"data", "policy.pth"} <= set(archive.namelist()) and archive.testzip() is None:
                    return path, steps
        except (zipfile.BadZipFile, OSError, EOFError):
            pass
        print(f"warning: checkpoint {path} is damaged; resuming from an older one", file=sys.stderr)
    return None


def save_checkpoint(model, out: Path, algo: str, steps: int) -> None:
    """Save a checkpoint so that it appears whole or not at all: each file is written under a
    partial name and renamed into place, the replay buffer (off-policy) before the model."""
    folder = out / "checkpoints"
    folder.mkdir(parents=True, exist_ok=True)
    if algo in OFF_POLICY and getattr(model, "replay_buffer", None) is not None:
        buffer = folder / f"{algo}_replay_buffer_{steps}_steps.pkl"
        model.save_replay_buffer(str(buffer.with_suffix(".partial.pkl")))
        os.replace(buffer.with_suffix(".partial.pkl"), buffer)
    path = folder / f"{algo}_{steps}_steps.zip"
    model.save(str(path.with_suffix(".partial.zip")))
    os.replace(path.with_suffix(".partial.zip"), path)


def add_meta(path: Path, config: TrainConfig) -> None:
    """Write beetle-sim's own entry into a saved archive (algorithm, action space, observation)."""
    meta = {
        "algo": config.algo,
        "action_type": config.actions,
        "observation": [name for name, _, _ in OBSERVATION],
        "train_config": config.identity(),
    }
    with zipfile.ZipFile(path, "a") as archive:
        if META_ENTRY not in archive.namelist():
            archive.writestr(META_ENTRY, json.dumps(meta, indent=1))


def prepare(config: TrainConfig, out: Path, command: str) -> None:
    from beetle_sim import __version__

    out.mkdir(parents=True, exist_ok=True)
    path = out / "config.json"
    record = json.loads(json.dumps({"config": config.identity(), "version": __version__}))
    if path.is_file():
        existing = json.loads(path.read_text())
        if {k: existing.get(k) for k in record} != record:
            raise ValueError(
                f"{out} holds a training run with other arguments or version ({existing.get('config')}); "
                "rerun with those (a larger --timesteps trains on), or choose another --out"
            )
    path.write_text(json.dumps({**record, "timesteps": config.timesteps, "command": command}, indent=1) + "\n")


def _atomic_checkpoints(every: int, out: Path, algo: str, on_checkpoint=None, should_stop=None):
    """SB3's checkpoint callback, saving through ``save_checkpoint``; ``on_checkpoint(steps)`` is
    called after each save, and training stops at the next step once ``should_stop()``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class AtomicCheckpoints(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls % every == 0:
                save_checkpoint(self.model, out, algo, self.num_timesteps)
                if on_checkpoint is not None:
                    on_checkpoint(self.num_timesteps)
            return should_stop is None or not should_stop()

    return AtomicCheckpoints()


def train(
    config: TrainConfig,
    out: Path,
    progress_bar: bool = False,
    command: str = "",
    on_checkpoint: Callable[[int], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> dict:
    """Train (or resume training) into ``out``; returns a summary. ``on_checkpoint(steps)`` runs
    after each checkpoint is saved (``train --seeds`` streams the files back from there);
    ``should_stop()``, checked every step, ends the training early."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    prepare(config, out, command)
    warnings.filterwarnings("ignore", "Training and eval env are not of the same type")
    torch.set_num_threads(1)  # 64-unit MLPs: one thread is fastest and keeps runs repeatable
    cls = algorithm_class(config.algo)
    resume = latest_checkpoint(out, config.algo)
    done_before = resume[1] if resume else 0
    if config.vec == "batched":
        from stable_baselines3.common.vec_env import VecMonitor

        from beetle_sim.envs.batched import BatchedReducedEnv

        (out / "monitor").mkdir(parents=True, exist_ok=True)
        batched = BatchedReducedEnv(
            config.envs,
            config.actions,
            population_seed=config.population_seed,
            seed=config.seed + done_before,
            profile=config.profile,
        )
        # VecMonitor always starts a new file: one per (re)start, so a resume keeps the old log.
        log = out / "monitor" / f"batched_from_{done_before}"
        env = VecMonitor(batched, filename=str(log), info_keywords=("is_success",))
    else:
        env = make_vec_env(
            make_env_fn(config, config.population_seed),
            n_envs=config.envs,
            seed=config.seed + done_before,
            vec_env_cls=SubprocVecEnv if config.envs > 1 else DummyVecEnv,
            monitor_dir=str(out / "monitor"),
            monitor_kwargs={"info_keywords": ("is_success",), "override_existing": not resume},
        )
    eval_env = make_vec_env(make_env_fn(config, config.eval_population_seed), n_envs=1, seed=10_000 + config.seed)
    tb = str(out / "tb")
    log = out / "eval" / "evaluations.npz"
    if resume and log.is_file():  # the evaluation callback starts a new log: keep the old one
        log.rename(log.with_name(f"evaluations_before_{done_before}.npz"))
    if resume:
        model = cls.load(str(resume[0]), env=env, device="cpu", tensorboard_log=tb)
        buffer = out / "checkpoints" / f"{config.algo}_replay_buffer_{resume[1]}_steps.pkl"
        if config.algo in OFF_POLICY and buffer.is_file():
            model.load_replay_buffer(str(buffer))
    else:
        model = cls("MlpPolicy", env, seed=config.seed, device="cpu", tensorboard_log=tb, verbose=0,
                    **algorithm_kwargs(config.hyper()))  # fmt: skip
    callbacks = CallbackList(
        [
            _atomic_checkpoints(
                max(config.checkpoint_every // config.envs, 1), out, config.algo, on_checkpoint, should_stop
            ),
            EvalCallback(
                eval_env,
                n_eval_episodes=config.eval_episodes,
                eval_freq=max(config.eval_every // config.envs, 1),
                log_path=str(out / "eval"),
                best_model_save_path=str(out / "eval"),
                deterministic=True,
                verbose=0,
            ),
        ]
    )
    remaining = config.timesteps - model.num_timesteps
    started = time.perf_counter()
    try:
        if remaining > 0:
            model.learn(
                remaining,
                callback=callbacks,
                reset_num_timesteps=False,
                tb_log_name=config.algo,
                progress_bar=progress_bar,
            )
    except KeyboardInterrupt:  # keep what was learnt: the rerun resumes from here
        save_checkpoint(model, out, config.algo, model.num_timesteps)
        env.close()
        raise
    wall = time.perf_counter() - started
    env.close()
    final = out / "model.zip"
    model.save(final)
    add_meta(final, config)
    best = out / "eval" / "best_model.zip"
    if best.is_file():
        add_meta(best, config)
    return _summary(config, out, model.num_timesteps, done_before, wall)


def _summary(config: TrainConfig, out: Path, steps: int, done_before: int, wall: float) -> dict:
    import numpy as np

    summary = {
        "algo": config.algo,
        "action_space": config.actions,
        "timesteps": steps,
        "resumed_from": done_before,
        "wall_s": wall,
        "steps_per_s": (steps - done_before) / max(wall, 1e-9),
        "model": str(out / "model.zip"),
    }
    log = out / "eval" / "evaluations.npz"
    if log.is_file():
        data = np.load(log)
        summary["eval_timesteps"] = data["timesteps"].tolist()
        summary["eval_mean_reward"] = data["results"].mean(axis=1).round(3).tolist()
        if "successes" in data and len(data["successes"]):
            summary["eval_success_rate"] = data["successes"].mean(axis=1).round(3).tolist()
    (out / "summary.json").write_text(jsonio.dumps(summary, indent=1) + "\n")
    return summary


def register(sub, common: argparse.ArgumentParser) -> None:
    d = TrainConfig()
    p = sub.add_parser("train", parents=[common], help="train a stable-baselines3 agent on the sine-path task")
    p.add_argument("--algo", choices=ALGORITHMS, default=d.algo)
    p.add_argument("--action-space", choices=("discrete", "continuous"), default=d.action_space or None)
    p.add_argument("--timesteps", type=int, default=d.timesteps, help="total env steps (decisions)")
    p.add_argument("--envs", type=int, default=d.envs, help="vectorised envs")
    p.add_argument(
        "--vec",
        choices=("subproc", "batched"),
        default=d.vec,
        help="subproc: one env per process; batched: all envs in one numpy batch (reduced backend)",
    )
    seeds = p.add_mutually_exclusive_group()
    add_seed(seeds, default=d.seed)
    seeds.add_argument(
        "--seeds",
        type=_seed_range,
        default=None,
        metavar="A..B",
        help="train once per seed A to B, each into OUT/seed_S, in parallel on Ray (--workers, --address)",
    )
    add_backend(p, d.backend)
    add_profile(p)
    add_seed(p, "--population", default=d.population_seed, help="population seed of training beetles")
    p.add_argument("--checkpoint-every", type=int, default=d.checkpoint_every, help="env steps")
    p.add_argument("--eval-every", type=int, default=d.eval_every, help="env steps")
    p.add_argument("--eval-episodes", type=int, default=d.eval_episodes)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a hyperparameter")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None, help="show a progress bar")
    bar.add_argument("--no-progress", dest="progress", action="store_false")
    p.add_argument("--out", type=output_folder, required=True)
    add_workers(p)
    p.set_defaults(run=run, workers=None)  # not given: DEFAULT_WORKERS with --seeds, refused without


def _seed_range(text: str) -> tuple[int, ...]:
    from beetle_sim.experiments.train_seeds import parse_seeds

    try:
        return parse_seeds(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def run(args: argparse.Namespace) -> dict:
    config = TrainConfig(
        algo=args.algo,
        action_space=args.action_space or "",
        timesteps=args.timesteps,
        envs=args.envs,
        vec=args.vec,
        seed=args.seed,
        backend=args.backend,
        population_seed=args.population,
        profile=args.profile,
        checkpoint_every=args.checkpoint_every,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        hyperparameters=parse_overrides(args.algo, args.set),
    )
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    command = "beetle-sim " + " ".join(sys.argv[1:])
    if args.seeds is not None:
        return _run_seeds(config, args, progress, command)
    if args.workers is not None or args.address is not None:
        raise ValueError(
            "--workers and --address spread several --seeds over Ray; one --seed trains in this process "
            "(its envs' processes: --envs)"
        )
    summary = train(config, args.out, progress_bar=progress, command=command)
    rates = summary.get("eval_success_rate") or [float("nan")]
    print(
        f"{config.algo} ({config.actions}): {summary['timesteps']} steps, {summary['wall_s']:.0f} s this run "
        f"({summary['steps_per_s']:.0f} steps/s); last evaluation success {100 * rates[-1]:.0f} %; "
        f"wrote {summary['model']}"
    )
    return summary


def _run_seeds(config: TrainConfig, args: argparse.Namespace, progress: bool, command: str) -> dict:
    from beetle_sim.executor import Executor
    from beetle_sim.experiments.options import DEFAULT_WORKERS
    from beetle_sim.experiments.train_seeds import train_seeds

    ex = Executor(DEFAULT_WORKERS if args.workers is None else args.workers, args.address)
    result = train_seeds(config, args.seeds, args.out, ex, command=command, progress=progress)
    rates = " / ".join(f"{100 * v:.0f}" for v in result["last_eval_success_rate"].values())
    mean, sd = result["mean_last_eval_success_rate"], result["sd_last_eval_success_rate"]
    print(
        f"{config.algo} ({config.actions}), seeds {args.seeds[0]}..{args.seeds[-1]}: {config.timesteps} steps each; "
        f"last evaluation success {rates} % (mean {100 * mean:.1f}, SD {100 * sd:.1f}); "
        f"wrote {args.out}/seed_*/model.zip and {args.out}/seeds.json"
    )
    return result
