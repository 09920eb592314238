"""Headless top-down rendering of the sine-path task, and MP4 recording of a trial.

MuJoCo's offscreen renderer draws the floor and the beetle from the scene's ``top_down`` camera;
the path, the origin and destination circles, the look-ahead ("carrot") target, a marker on the
beetle and its filtered trail are added as user geoms. Works with ``MUJOCO_GL=egl``.
"""

from __future__ import annotations

import itertools
from pathlib import Path as FilePath

import mujoco
import numpy as np

_PATH_RGBA = np.array([0.1, 0.1, 0.1, 1.0], dtype=np.float32)
_ORIGIN_RGBA = np.array([0.2, 0.6, 0.2, 0.5], dtype=np.float32)
_GOAL_RGBA = np.array([0.8, 0.2, 0.2, 0.5], dtype=np.float32)
_CARROT_RGBA = np.array([1.0, 0.55, 0.0, 1.0], dtype=np.float32)
_BEETLE_RGBA = np.array([0.1, 0.3, 0.9, 1.0], dtype=np.float32)
_TRAIL_RGBA = np.array([0.2, 0.45, 1.0, 0.8], dtype=np.float32)
_IDENTITY = np.eye(3).ravel()


class TopDownRenderer:
    """Renders an env's current physics state, or given physics states, from above."""

    def __init__(self, env, height: int = 480, width: int = 640):
        self.env = env
        model = env.beetle.walker.model
        self.renderer = mujoco.Renderer(model, height, width, max_geom=2000)
        self.data = mujoco.MjData(model)
        self._state_kind = mujoco.mjtState.mjSTATE_FULLPHYSICS

    def _add(self, scene, kind, size, pos, rgba):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, kind, np.asarray(size, float), np.asarray(pos, float), _IDENTITY, rgba)
        scene.ngeom += 1

    def _connect(self, scene, a, b, width, rgba, z):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), _IDENTITY, rgba)
        mujoco.mjv_connector(
            geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.array([a[0], a[1], z]), np.array([b[0], b[1], z])
        )
        scene.ngeom += 1

    def frame(self, state: np.ndarray | None = None) -> np.ndarray:
        """An RGB frame (H, W, 3) of ``state`` (default: the env's current physics state)."""
        env = self.env
        walker = env.beetle.walker
        if state is None:
            mujoco.mj_getState(walker.model, walker.data, scratch := np.empty(walker.state_size), self._state_kind)
            state = scratch
        mujoco.mj_setState(walker.model, self.data, state, self._state_kind)
        mujoco.mj_forward(walker.model, self.data)
        self.renderer.update_scene(self.data, camera="top_down")
        scene = self.renderer.scene
        points = env.path.points[:: max(1, len(env.path.points) // 120)]
        points = np.vstack([points, env.path.points[-1]])
        for a, b in itertools.pairwise(points):
            self._connect(scene, a, b, 1.5, _PATH_RGBA, 0.5)
        for centre, rgba in ((env.path.origin_mm, _ORIGIN_RGBA), (env.path.destination_mm, _GOAL_RGBA)):
            self._add(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, [env.goal_radius_mm, 0.2, 0], [*centre, 0.3], rgba)
        trail = env.trail()[:, 1:3]
        trail = trail[:: max(1, len(trail) // 300)]
        for a, b in itertools.pairwise(trail):
            self._connect(scene, a, b, 1.2, _TRAIL_RGBA, 0.8)
        if env.carrot_mm is not None:
            self._add(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [7.0, 0, 0], [*env.carrot_mm, 4.0], _CARROT_RGBA)
        thorax = self.data.body("thorax").xpos
        self._add(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [9.0, 0, 0], [thorax[0], thorax[1], 12.0], _BEETLE_RGBA)
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


def render_top_down(env) -> np.ndarray:
    if env._renderer is None:
        env._renderer = TopDownRenderer(env, *env.render_size)
    return env._renderer.frame()


def record_mp4(
    env, act, path: str | FilePath, fps: int = 20, seed: int | None = 0, options: dict | None = None
) -> dict:
    """Run one episode of ``env`` (its unwrapped SinePathEnv) and write it as an MP4.

    ``act(observation) -> action``; frames are taken ``fps`` times per simulated second from the
    physics states inside each step, so the video plays in real time.
    """
    import imageio.v2 as imageio

    env = env.unwrapped
    walker = env.beetle.walker
    every = max(1, round(1.0 / (fps * walker.dt)))
    captured: list[np.ndarray] = []
    walker.on_states = lambda states: captured.extend(states[every - 1 :: every])
    renderer = TopDownRenderer(env, *env.render_size)
    path = FilePath(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = imageio.get_writer(str(path), fps=fps, codec="libx264", macro_block_size=8)
    try:
        obs, info = env.reset(seed=seed, options=options)
        writer.append_data(renderer.frame())
        steps, done = 0, False
        while not done:
            captured.clear()
            obs, _, terminated, truncated, info = env.step(act(obs))
            steps += 1
            for state in captured:
                writer.append_data(renderer.frame(state))
            done = terminated or truncated
    finally:
        writer.close()
        walker.on_states = None
        renderer.close()
    return {
        "video": str(path),
        "steps": steps,
        "outcome": info["outcome"],
        "success": info["success"],
        "navigation_time_s": info["navigation_time_s"],
        "frames_per_second": fps,
    }
