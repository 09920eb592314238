"""The body's learned map from desired motion (forward speed, yaw rate) to the CPG's drive.

The response model says how the beetle wants to move; this map says which descending drive
makes the MuJoCo body move so. It is learned from physics rollouts by ``beetle-sim calibrate``
(``calibrate``), stored in ``assets/drive_map.json``, and evaluated in numpy.

Drives are kept on the diamond |forward| + |turn| <= 1, where neither side's drive saturates;
there the drive -> motion map is one-to-one (speed and yaw rate grow together along a ray), so
it has an inverse to learn. The network's form makes the map mirror-symmetric (the turn drive
is odd in the yaw rate) and exact at rest (no motion -> no drive).

It is learned for forward walking. A backward walk (a desired speed below 0) takes the mirrored
drive: the forward drive of the same speed, negated, and the same turn drive. The body is
symmetric front to back to within a few per cent: at drive (-f, t) it walks at minus the speed and
turns at the yaw rate of (f, t) (``tests/test_walk.py``).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beetle_sim.walker import Walker

SPEED_SCALE_MM_S = 80.0
YAW_SCALE_DEG_S = 250.0


def project_to_diamond(forward: np.ndarray, turn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scale (forward, turn) pairs onto |forward| + |turn| <= 1, keeping their ratio."""
    norm = np.maximum(np.abs(forward) + np.abs(turn), 1.0)
    return forward / norm, turn / norm


@dataclass(frozen=True)
class DriveMap:
    """A tanh MLP (2 -> hidden -> hidden -> 2), weights as numpy arrays."""

    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    meta: dict

    def __post_init__(self) -> None:
        object.__setattr__(self, "_rest", self._net(np.zeros((1, 2))))  # the output at rest, once

    def _net(self, x: np.ndarray) -> np.ndarray:
        h = x
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w + b
            if k < len(self.weights) - 1:
                h = np.tanh(h)
        return h

    def __call__(self, speed_mm_s, yaw_deg_s) -> tuple[np.ndarray, np.ndarray]:
        """Drive (forward, turn) arrays for desired forward speed (mm/s; below 0 walks backwards,
        by the mirrored drive) and yaw rate (deg/s)."""
        speed = np.asarray(speed_mm_s, dtype=float)
        backwards = speed < 0
        v = np.abs(speed) / SPEED_SCALE_MM_S
        w = np.asarray(yaw_deg_s, dtype=float) / YAW_SCALE_DEG_S
        v, w, backwards = np.broadcast_arrays(v, w, backwards)
        x = np.stack([v.ravel(), w.ravel()], axis=1)
        mirrored = x * [1.0, -1.0]
        out, out_m, rest = self._net(x), self._net(mirrored), self._rest
        forward = 0.5 * (out[:, 0] + out_m[:, 0]) - rest[0, 0]
        turn = 0.5 * (out[:, 1] - out_m[:, 1])
        forward, turn = project_to_diamond(np.maximum(forward, 0.0), turn)
        forward = np.where(backwards.ravel(), -forward, forward)
        return forward.reshape(v.shape), turn.reshape(v.shape)

    def to_json(self) -> dict:
        return {
            "weights": [w.tolist() for w in self.weights],
            "biases": [b.tolist() for b in self.biases],
            "meta": self.meta,
        }

    @classmethod
    def from_json(cls, data: dict) -> DriveMap:
        weights = tuple(np.asarray(w, dtype=float) for w in data["weights"])
        biases = tuple(np.asarray(b, dtype=float) for b in data["biases"])
        if not weights or weights[0].shape[0] != 2 or weights[-1].shape[1] != 2 or len(weights) != len(biases):
            raise ValueError("drive map weights must chain 2 inputs to 2 outputs")
        return cls(weights, biases, data.get("meta", {}))


def load_drive_map(path: str | Path | None = None) -> DriveMap:
    """The calibrated map (default ``assets/drive_map.json``), with a clear error if unusable."""
    from beetle_sim.model_files import assets_dir

    path = Path(path) if path is not None else assets_dir() / "drive_map.json"
    if not path.is_file():
        raise FileNotFoundError(f"drive map {str(path)!r} not found (regenerate: beetle-sim calibrate)")
    try:
        return DriveMap.from_json(json.loads(path.read_text()))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{str(path)!r} is not a beetle-sim drive map: {err}") from err


def measure_motion(walker: Walker, forward: float, turn: float, settle_s: float, measure_s: float, seed: int):
    """Steady forward speed (mm/s, along the heading) and yaw rate (deg/s) at a constant drive."""
    walker.reset(seed=seed)
    walker.walk(settle_s, forward, turn)
    pose = walker.walk(measure_s, forward, turn)
    heading = np.unwrap(pose.heading_rad)
    vx, vy = np.gradient(pose.x_mm, pose.time_s), np.gradient(pose.y_mm, pose.time_s)
    speed = float(np.mean(vx * np.cos(heading) + vy * np.sin(heading)))
    yaw = math.degrees(float(heading[-1] - heading[0])) / float(pose.time_s[-1] - pose.time_s[0])
    return speed, yaw


def diamond_grid(step: float) -> np.ndarray:
    """Drives (forward >= 0, turn) on a grid inside |forward| + |turn| <= 1."""
    points = []
    for forward in np.arange(0.0, 1.0 + 1e-9, step):
        for turn in np.arange(-(1.0 - forward), 1.0 - forward + 1e-9, step):
            points.append((round(float(forward), 6), round(float(turn), 6)))
    return np.array(points)


def _train(motion: np.ndarray, drive: np.ndarray, hidden: int, seed: int, steps: int) -> DriveMap:
    import torch

    torch.manual_seed(seed)
    x = torch.tensor(motion / [SPEED_SCALE_MM_S, YAW_SCALE_DEG_S], dtype=torch.float64)
    y = torch.tensor(drive, dtype=torch.float64)
    net = torch.nn.Sequential(
        torch.nn.Linear(2, hidden),
        torch.nn.Tanh(),
        torch.nn.Linear(hidden, hidden),
        torch.nn.Tanh(),
        torch.nn.Linear(hidden, 2),
    ).double()
    mirror = torch.tensor([1.0, -1.0], dtype=torch.float64)

    def predict(inputs):  # the same symmetric form as DriveMap.__call__, before projection
        out, out_m, rest = net(inputs), net(inputs * mirror), net(torch.zeros(1, 2, dtype=torch.float64))
        return torch.stack([0.5 * (out[:, 0] + out_m[:, 0]) - rest[0, 0], 0.5 * (out[:, 1] - out_m[:, 1])], 1)

    optimizer = torch.optim.LBFGS(net.parameters(), max_iter=steps, line_search_fn="strong_wolfe")

    def closure():
        optimizer.zero_grad()
        loss = torch.mean((predict(x) - y) ** 2)
        loss.backward()
        return loss

    optimizer.step(closure)
    layers = [m for m in net if isinstance(m, torch.nn.Linear)]
    return DriveMap(
        tuple(m.weight.detach().numpy().T.copy() for m in layers),
        tuple(m.bias.detach().numpy().copy() for m in layers),
        {},
    )


def calibrate(
    walker: Walker | None = None,
    grid_step: float = 0.1,
    held_out: int = 24,
    settle_s: float = 1.0,
    measure_s: float = 3.0,
    hidden: int = 24,
    seed: int = 0,
    progress=None,
) -> tuple[DriveMap, dict]:
    """Learn the drive map from physics rollouts; report its error on held-out rollouts.

    Training: constant drives on a grid of the diamond, each walked ``settle_s`` then measured
    over ``measure_s``. Held out: motions reached by random drives (not on the grid), mapped
    back to drives and walked again; the error is the realised motion minus the requested.
    """
    walker = walker or Walker()
    started = time.perf_counter()
    grid = diamond_grid(grid_step)
    rng = np.random.default_rng(seed)
    tests = []
    while len(tests) < held_out:  # random drives in the diamond with forward >= 0
        f, t = rng.uniform(0.0, 1.0), rng.uniform(-1.0, 1.0)
        if f + abs(t) <= 1.0:
            tests.append((f, t))
    total = len(grid) + 2 * held_out
    done = 0

    def step():
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)

    motion = []
    for k, (f, t) in enumerate(grid):
        motion.append(measure_motion(walker, f, t, settle_s, measure_s, seed=k))
        step()
    motion = np.array(motion)
    # Mirror images: the body is left-right symmetric, so a turn drive of -t gives -yaw.
    x = np.concatenate([motion, motion * [1.0, -1.0]])
    y = np.concatenate([grid, grid * [1.0, -1.0]])
    drive_map = _train(x, y, hidden, seed, steps=2000)
    fitted_f, fitted_t = drive_map(motion[:, 0], motion[:, 1])
    train_rmse = float(np.sqrt(np.mean((fitted_f - grid[:, 0]) ** 2 + (fitted_t - grid[:, 1]) ** 2)))

    targets, realised = [], []
    for k, (f, t) in enumerate(tests):
        target = measure_motion(walker, f, t, settle_s, measure_s, seed=1000 + k)
        step()
        mf, mt = drive_map(target[0], target[1])
        realised.append(measure_motion(walker, float(mf), float(mt), settle_s, measure_s, seed=2000 + k))
        targets.append(target)
        step()
    targets, realised = np.array(targets), np.array(realised)
    err = realised - targets
    report = {
        "training_rollouts": len(grid),
        "held_out_rollouts": held_out,
        "train_drive_rmse": train_rmse,
        "held_out_speed_rmse_mm_s": float(np.sqrt(np.mean(err[:, 0] ** 2))),
        "held_out_speed_max_abs_mm_s": float(np.abs(err[:, 0]).max()),
        "held_out_yaw_rmse_deg_s": float(np.sqrt(np.mean(err[:, 1] ** 2))),
        "held_out_yaw_max_abs_deg_s": float(np.abs(err[:, 1]).max()),
        "held_out_speed_range_mm_s": [float(targets[:, 0].min()), float(targets[:, 0].max())],
        "held_out_yaw_range_deg_s": [float(targets[:, 1].min()), float(targets[:, 1].max())],
        "wall_s": time.perf_counter() - started,
    }
    meta = {
        "grid_step": grid_step,
        "settle_s": settle_s,
        "measure_s": measure_s,
        "hidden": hidden,
        "seed": seed,
        "timestep_s": walker.dt,
        "report": report,
        "held_out": {"target": targets.tolist(), "realised": realised.tolist()},
        # The forward map (drive -> steady motion) the reduced backend interpolates.
        "grid": {"drive": grid.tolist(), "motion": motion.tolist()},
    }
    return DriveMap(drive_map.weights, drive_map.biases, meta), report


def save_drive_map(drive_map: DriveMap, path: Path) -> None:
    path.write_text(json.dumps(drive_map.to_json(), indent=1) + "\n")
