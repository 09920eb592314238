"""``beetle-sim bench``: simulated seconds per wall second, each case beside a baseline, one run.

Cases run interleaved on the same model in one process pinned to one CPU core, ``--repeats``
times each; the median is reported. ``bare`` steps precomputed gait controls through
``mujoco.rollout`` (MuJoCo alone, the ceiling); ``walk`` is the gait-driven walk, CPG included;
``env`` is ``BeetleSim/SinePath-v0`` at t_update 1 s under seeded random actions (response
model, drive map, motion capture, observation and reward included; resets too); ``reduced`` is
the reduced (planar-kinematics) backend as RL trains on it, ``BatchedReducedEnv`` stepping
``BATCH_ENVS`` protocol-style sessions at once on the same core (``reduced_env_rtf``: simulated
seconds of all of them per wall second); ``reduced_single`` is one ``SinePathEnv(backend="reduced")``.

Then the process is let onto every core for the batched physics: ``physics_batched`` is
``BatchedPhysicsEnv`` stepping ``PHYSICS_BATCH`` protocol sessions (K MuJoCo bodies on all cores)
under the same random actions, beside two bare multi-threaded ``mujoco.rollout`` ceilings:
``bare_replay``, the very chunks the env stepped (the same K bodies, start states, warm-starts
and controls) replayed, and ``bare_batched``, K bodies under the constant bench drive; the ratios
are to the single physics env above (``physics_batched_vs_env``) and to those ceilings.
Last, ``ray_scaling``: a batch of physics trials on an embedded Ray instance, 2 CPUs against 1,
beside ``thread_scaling``, the same batch on 2 threads against 1 in this process without Ray.
``--decision-clock`` sets the envs' clock (a step lasts t_update, or t_update plus its train).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import mujoco
import numpy as np
from mujoco import rollout

from beetle_sim.envs.task import DECISION_CLOCKS, DEFAULT_DECISION_CLOCK
from beetle_sim.experiments.options import bounded_int
from beetle_sim.gait import Drive
from beetle_sim.walker import Walker

BATCH_ENVS = 256
BENCH_PROFILE = "s1"
"""The beetle every case steps: the profile the issue-11 and issue-13 targets were set on, held
fixed so that a change of the default profile (a beetle that freezes, stops or times out at other
moments) does not read as a change of speed between commits."""
PHYSICS_BATCH = 8
RAY_BEETLES = 8
BENCH_DRIVE = Drive(forward=0.6, turn=0.2)
"""A walking, gently turning beetle: all legs stepping, contacts changing."""


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("bench", parents=[common], help="measure simulation speed (real-time factors)")
    p.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per case and repeat")
    p.add_argument("--repeats", type=int, default=3, help="repeats per case; the median is reported")
    p.add_argument("--cpu", type=int, default=None, help="core to pin to (default: the first allowed)")
    p.add_argument(
        "--ray-beetles",
        type=bounded_int(2, 1000),
        default=RAY_BEETLES,
        help=f"physics trials in ray_scaling's batch (default {RAY_BEETLES})",
    )
    p.add_argument(
        "--decision-clock",
        choices=DECISION_CLOCKS,
        default=DEFAULT_DECISION_CLOCK,
        help=f"the envs' decision clock (see `sweep --help`); default {DEFAULT_DECISION_CLOCK}",
    )
    p.set_defaults(run=run)


def pin_to_one_core(cpu: int | None) -> int | None:
    """Restrict this process to one core so the figures are single-core figures."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    allowed = sorted(os.sched_getaffinity(0))
    chosen = allowed[0] if cpu is None else cpu
    if chosen not in allowed:
        raise ValueError(f"--cpu must be one of {allowed}, got {cpu}")
    os.sched_setaffinity(0, {chosen})
    return chosen


def _time_bare(walker: Walker, start: np.ndarray, control: np.ndarray) -> float:
    data = mujoco.MjData(walker.model)
    t0 = time.perf_counter()
    rollout.rollout(walker.model, data, start[None], control[None])
    return time.perf_counter() - t0


def _time_walk(walker: Walker, seconds: float) -> float:
    walker.reset(seed=0)
    t0 = time.perf_counter()
    walker.walk(seconds, BENCH_DRIVE.forward, BENCH_DRIVE.turn)
    return time.perf_counter() - t0


def _time_env(env, seconds: float) -> tuple[float, int, float]:
    """Step the sine-path env with seeded random actions for ``seconds`` of simulated time
    (resetting as episodes end); return wall time, env steps and simulated seconds."""
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    simulated, steps, before = 0.0, 0, 0.0
    t0 = time.perf_counter()
    while simulated < seconds:
        _, _, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
        simulated += info["time_s"] - before
        before = info["time_s"]
        steps += 1
        if terminated or truncated:
            env.reset(seed=steps)
            before = 0.0
    return time.perf_counter() - t0, steps, simulated


def _time_batched(env, seconds: float) -> tuple[float, float]:
    """Step the batched reduced env with seeded random actions until ``seconds`` of simulated
    time have passed over all its envs; return wall time and simulated seconds."""
    rng = np.random.default_rng(0)
    env.seed(0)
    env.reset()
    simulated = 0.0
    t0 = time.perf_counter()
    while simulated < seconds:
        before = env.task.time_s.copy()
        _, _, dones, infos = env.step(rng.integers(env.action_space.n, size=env.num_envs))
        # A step lasts t_update plus its train (the decision clock); an ended trial is reset, so
        # its time is in its info.
        ended = [infos[e]["navigation_time_s"] - before[e] for e in np.flatnonzero(dones)]
        simulated += float((env.task.time_s - before)[~dones].sum()) + sum(ended)
    return time.perf_counter() - t0, simulated


def _time_bare_batched(walker: Walker, starts: np.ndarray, controls: np.ndarray, threads: int) -> float:
    datas = [mujoco.MjData(walker.model) for _ in range(threads)]
    with rollout.Rollout(nthread=threads) as pool:
        t0 = time.perf_counter()
        pool.rollout(walker.model, datas, starts, controls)
        return time.perf_counter() - t0


def _time_replay(model, chunks: list, threads: int) -> float:
    """A bare multi-threaded rollout of recorded chunks (start, warm-start, controls), the
    chunks of one env step together in one call; returns wall time."""
    datas = [mujoco.MjData(model) for _ in range(threads)]
    steps: list[list] = []
    for chunk in chunks:  # consecutive chunks of equal length: one env step's bodies
        if steps and len(steps[-1]) < PHYSICS_BATCH and len(steps[-1][0][2]) == len(chunk[2]):
            steps[-1].append(chunk)
        else:
            steps.append([chunk])
    with rollout.Rollout(nthread=threads) as pool:
        t0 = time.perf_counter()
        for group in steps:
            pool.rollout(
                model,
                datas,
                np.stack([c[0] for c in group]),
                np.stack([c[2] for c in group]),
                initial_warmstart=np.stack([c[1] for c in group]),
            )
        return time.perf_counter() - t0


def run_batched_physics(seconds: float, repeats: int, decision_clock: str = DEFAULT_DECISION_CLOCK) -> dict:
    """The batched physics env on every allowed core, beside bare multi-threaded rollouts: of the
    very chunks the env stepped (``bare_replay``: the same K bodies under the same controls, the
    env's own ceiling) and of K bodies under the constant bench drive (``bare_batched``)."""
    from beetle_sim.envs.batched import BatchedPhysicsEnv

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    env = BatchedPhysicsEnv(
        num_envs=PHYSICS_BATCH,
        t_updates=(1.0,),
        population_seed=0,
        action_type="discrete",
        decision_clock=decision_clock,
        profile=BENCH_PROFILE,
    )
    walker = Walker(num_bodies=PHYSICS_BATCH)
    n = round(seconds / walker.dt)
    starts, controls = [], []
    for k in range(PHYSICS_BATCH):
        walker.reset(seed=k, index=k)
        starts.append(walker.states[k].copy())
        controls.append(walker.controls(np.full(n, BENCH_DRIVE.forward), np.full(n, BENCH_DRIVE.turn), k))
    starts, controls = np.stack(starts), np.stack(controls)
    env_walker = env.task.beetles.body.walker
    _time_batched(env, 2.0 * PHYSICS_BATCH)
    batched, bare, replay = [], [], []
    chunks: list = []
    for _ in range(repeats):
        chunks.clear()
        env_walker.on_roll = lambda *chunk: chunks.append(chunk)
        wall, simulated = _time_batched(env, seconds * PHYSICS_BATCH)
        env_walker.on_roll = None
        batched.append(simulated / wall)
        replayed = sum(len(c[2]) for c in chunks) * walker.dt
        replay.append(replayed / _time_replay(walker.model, chunks, cores))
        bare.append(seconds * PHYSICS_BATCH / _time_bare_batched(walker, starts, controls, cores))
    env.close()
    walker.close()
    rtf, replay_rtf, bare_rtf = (statistics.median(v) for v in (batched, replay, bare))
    return {
        "physics_batched_rtf": rtf,
        "bare_replay_rtf": replay_rtf,
        "physics_batched_vs_replay": rtf / replay_rtf,
        "bare_batched_rtf": bare_rtf,
        "physics_batched_vs_bare": rtf / bare_rtf,
        "physics_batch_envs": PHYSICS_BATCH,
        "physics_batch_cores": cores,
    }


def _time_units(ex, units: list, cpus: int) -> float:
    from beetle_sim.experiments.sweep import run_chunk

    started = time.perf_counter()
    for _ in ex.stream(run_chunk, units, cpus=cpus):
        pass
    return time.perf_counter() - started


def run_ray_scaling(repeats: int, beetles: int = RAY_BEETLES) -> dict:
    """The same batch of physics trials (``beetles`` beetles, one trial each) on an embedded
    Ray instance of two CPUs: as the sweep runs it (one chunk whose bodies step on 2 cores against
    1) and as two single-core tasks of half the beetles each against one task of all of them.
    Ray's start-up and the workers' imports are outside the timing (a warm-up run first).
    Beside them, interleaved, the baseline: the same chunk on 2 threads against 1 in this process,
    no Ray (``thread_scaling``), what the host's two cores give the physics by themselves."""
    from beetle_sim.executor import Executor
    from beetle_sim.experiments.protocol import SweepConfig, design
    from beetle_sim.experiments.sweep import split

    config = SweepConfig(beetles=beetles, trials=1, profile=BENCH_PROFILE)
    work = [([spec], None) for spec in design(config)]
    halves = split(work, 2)
    here = Executor(1)  # the same chunks in this process, without Ray: the host's own scaling
    _time_units(here, [(config, halves[0], 1)], 1)
    with Executor(2) as ex:
        ex.start()
        _time_units(ex, [(config, half, 1) for half in halves], 1)  # both workers import and warm up
        one, threads, tasks, here_one, here_two = [], [], [], [], []
        for _ in range(repeats):
            one.append(_time_units(ex, [(config, work, 1)], 1))
            threads.append(_time_units(ex, [(config, work, 2)], 2))
            tasks.append(_time_units(ex, [(config, half, 1) for half in halves], 1))
            here_one.append(_time_units(here, [(config, work, 1)], 1))
            here_two.append(_time_units(here, [(config, work, 2)], 1))
    one_s = statistics.median(one)
    scaling = one_s / statistics.median(threads)
    host = statistics.median(here_one) / statistics.median(here_two)
    return {
        "ray_scaling": scaling,
        "ray_scaling_tasks": one_s / statistics.median(tasks),
        "ray_one_worker_s": one_s,
        "ray_beetles": beetles,
        "thread_scaling": host,
        "ray_vs_thread_scaling": scaling / host,
    }


def run_bench(seconds: float = 10.0, repeats: int = 3, decision_clock: str = DEFAULT_DECISION_CLOCK) -> dict:
    """The benchmark itself; returns real-time factors and per-step times."""
    from beetle_sim.envs.batched import BatchedReducedEnv
    from beetle_sim.envs.sine_path import SinePathEnv

    walker = Walker()
    n = round(seconds / walker.dt)
    walker.reset(seed=0)
    start = np.empty(walker.state_size)
    mujoco.mj_getState(walker.model, walker.data, start, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    control = walker.controls(np.full(n, BENCH_DRIVE.forward), np.full(n, BENCH_DRIVE.turn))
    _time_walk(walker, min(seconds, 1.0))  # warm caches and allocations before timing
    clock = {"decision_clock": decision_clock, "profile": BENCH_PROFILE}
    env = SinePathEnv(t_update=1.0, action_type="discrete", **clock)  # seeded random actions of the 16
    _time_env(env, 2.0)
    reduced = SinePathEnv(t_update=1.0, backend="reduced", action_type="discrete", **clock)
    _time_env(reduced, 2.0)
    batched = BatchedReducedEnv(
        num_envs=BATCH_ENVS, t_updates=(1.0,), population_seed=0, action_type="discrete", **clock
    )
    _time_batched(batched, 2.0 * BATCH_ENVS)

    bare, walk, env_rtf, env_sps, reduced_rtf, single_rtf = [], [], [], [], [], []
    for _ in range(repeats):
        bare.append(_time_bare(walker, start, control))
        walk.append(_time_walk(walker, seconds))
        wall, steps, simulated = _time_env(env, seconds)
        env_rtf.append(simulated / wall)
        env_sps.append(steps / wall)
        wall, steps, simulated = _time_env(reduced, 10 * seconds)
        single_rtf.append(simulated / wall)
        wall, simulated = _time_batched(batched, 1000 * seconds)
        reduced_rtf.append(simulated / wall)
    bare_s, walk_s = statistics.median(bare), statistics.median(walk)
    walk_rtf = seconds / walk_s
    return {
        "env_rtf": statistics.median(env_rtf),
        "env_steps_per_s": statistics.median(env_sps),
        "env_overhead": 1.0 - statistics.median(env_rtf) / walk_rtf,
        "reduced_env_rtf": statistics.median(reduced_rtf),
        "reduced_vs_physics_env": statistics.median(reduced_rtf) / statistics.median(env_rtf),
        "reduced_batch_envs": BATCH_ENVS,
        "reduced_single_env_rtf": statistics.median(single_rtf),
        "reduced_single_vs_physics_env": statistics.median(single_rtf) / statistics.median(env_rtf),
        "bare_rtf": seconds / bare_s,
        "walk_rtf": walk_rtf,
        "walk_vs_bare": bare_s / walk_s,
        "bare_step_us": 1e6 * bare_s / n,
        "walk_step_us": 1e6 * walk_s / n,
        "timestep_s": walker.dt,
        "decision_clock": decision_clock,
        "profile": BENCH_PROFILE,
        "seconds": seconds,
        "repeats": repeats,
    }


def run(args: argparse.Namespace) -> dict:
    if not 0.1 <= args.seconds <= 600:
        raise ValueError(f"--seconds must be in [0.1, 600], got {args.seconds}")
    if not 1 <= args.repeats <= 100:
        raise ValueError(f"--repeats must be in [1, 100], got {args.repeats}")
    allowed = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    cpu = pin_to_one_core(args.cpu)
    result = run_bench(args.seconds, args.repeats, args.decision_clock)
    if allowed is not None:
        os.sched_setaffinity(0, allowed)  # the batched physics runs on every core
    result.update(run_batched_physics(args.seconds, args.repeats, args.decision_clock))
    result.update(run_ray_scaling(args.repeats, args.ray_beetles))
    result["physics_batched_vs_env"] = result["physics_batched_rtf"] / result["env_rtf"]
    result.update({"cpu": cpu, "machine": platform.processor() or platform.machine(), "mujoco": mujoco.__version__})
    print(
        f"bench: {args.seconds:g} simulated s per case, median of {args.repeats}, one core (cpu {cpu}), "
        f"decision clock {args.decision_clock}, profile {BENCH_PROFILE}"
    )
    print(f"{'case':<8}{'sim s / wall s':>16}{'us / step':>12}")
    print(f"{'bare':<8}{result['bare_rtf']:>16.1f}{result['bare_step_us']:>12.1f}")
    print(f"{'walk':<8}{result['walk_rtf']:>16.1f}{result['walk_step_us']:>12.1f}")
    env_line = f"{'env':<8}{result['env_rtf']:>16.1f}{'':>12}"
    print(f"{env_line}  ({result['env_steps_per_s']:.1f} env steps/s at t_update 1.0 s)")
    print(
        f"{'reduced':<8}{result['reduced_env_rtf']:>16.1f}{'':>12}  (the reduced backend batched, "
        f"{BATCH_ENVS} envs on this core: {result['reduced_vs_physics_env']:.1f}x the physics env)"
    )
    print(
        f"{'reduced1':<8}{result['reduced_single_env_rtf']:>16.1f}{'':>12}  (one reduced env alone: "
        f"{result['reduced_single_vs_physics_env']:.1f}x the physics env)"
    )
    print(
        f"{f'physics{PHYSICS_BATCH}':<8}{result['physics_batched_rtf']:>16.1f}{'':>12}  (batched physics, "
        f"{PHYSICS_BATCH} bodies on {result['physics_batch_cores']} cores: "
        f"{result['physics_batched_vs_env']:.2f}x the physics env, "
        f"{100 * result['physics_batched_vs_replay']:.0f} % of a bare multi-threaded rollout of the same "
        f"chunks, {result['bare_replay_rtf']:.1f}; {100 * result['physics_batched_vs_bare']:.0f} % of one "
        f"under the constant bench drive, {result['bare_batched_rtf']:.1f})"
    )
    print(
        f"ray     {result['ray_scaling']:.2f}x  ({result['ray_beetles']} physics trials on 2 Ray CPUs against 1, "
        f"{result['ray_one_worker_s']:.1f} s on one, the bodies stepped by threads as the sweep does; "
        f"as two single-core tasks: {result['ray_scaling_tasks']:.2f}x; the same chunk on 2 threads in "
        f"this process, no Ray: {result['thread_scaling']:.2f}x)"
    )
    print(
        f"walk runs at {100 * result['walk_vs_bare']:.0f} % of bare stepping; the sine-path env adds "
        f"{100 * result['env_overhead']:.1f} % over the walk"
    )
    return result
