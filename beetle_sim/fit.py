"""Fit the response model to Table S1 and the response figures (``beetle-sim fit``).

Likelihood (simulated method of moments): the response model is simulated on the
characterisation protocol (``beetle_sim.characterization``) at the level of commanded motion,
for many Monte-Carlo beetles with fixed random numbers; each Table S1 cell's trimmed mean and
SD are compared with the paper's under their Gaussian sampling distributions,
``mean ~ N(m, s²/n)`` and ``sd ~ N(s, s²/(2(n-1)))``, with n = 859/8 stimuli per cell (the
per-cell counts are not published). The negative log-likelihood, summed over the 8 cells, is
minimised over the six turning parameters (saturated yaw rate at 10 Hz and its slope per Hz, and
the gain's log-SD, per antenna) with Nelder-Mead.

Figure-level facts enter in closed form: the rise time constant from Fig. 1D/S2 (95 % of the
saturated level ~100 ms after onset, given the assumed latency), and the elytra gain from Fig. 1F
(mean forward-speed increase ~40 mm/s in the protocol's speed window).

What a Table S1 cell's angle includes, in the emulation as in the physics: the contralateral
response over the turn window, the beetle's own heading wander over it (an Ornstein-Uhlenbeck
yaw rate, integrated exactly), beetle and stimulus gain variability, the session's attenuation
as the protocol's stimuli accumulate, and the responses that fail (``antenna_miss_probability``:
no turn, the wander alone; ``antenna_stop_probability``: the beetle stops, no turn and no
wander; ``antenna_backup_probability``: it walks backwards, no turn, the wander alone; each
times the session's ``failure_fatigue``), drawn from their own random numbers, so
that without them nothing else changes. Freezes and escapes, which depend on the time between
stimuli, are not emulated (``characterize`` runs them).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from beetle_sim.characterization import FREQUENCY_BINS_HZ, CharacterizationProtocol, frequency_bin
from beetle_sim.reference import TABLE_S1_STIMULI, load_table_s1
from beetle_sim.response import (
    FITTED_FIELDS,
    ResponseParams,
    SessionState,
    correlated_sides,
    draw_traits,
    failure_chances,
    train_response,
    train_response_integral,
)
from beetle_sim.stimuli import AntennaStimulus, ElytraStimulus, Side

ELYTRA_SPEED_GAIN_MM_S = 40.0
"""Fig. 1F / 3.1: elytra stimulation raises forward speed "~40 mm/s averagely"."""


def ou_integral_sd(window_s: float, tau_s: float) -> float:
    """SD of ∫₀^W x dt for a unit-variance Ornstein-Uhlenbeck process x with time constant τ."""
    r = window_s / tau_s
    return tau_s * math.sqrt(2.0 * (r - 1.0 + math.exp(-r)))


@dataclass
class _Emulation:
    """Per-stimulus quantities of the emulated protocol that the fitted parameters do not change."""

    side: np.ndarray  # 0 left antenna, 1 right
    frequency: np.ndarray
    duration: np.ndarray  # the train durations the protocol delivered, s
    bin: np.ndarray
    attenuation: np.ndarray
    lost: np.ndarray  # the session's mean lost responsiveness after each stimulus (failure_fatigue's measure)
    z_beetle: np.ndarray
    z_stimulus: np.ndarray
    wander_deg: np.ndarray  # heading wander over the turn window, deg (already scaled)
    elytra_attenuation: np.ndarray
    elytra_duration_s: float  # the protocol's elytra train, s
    z_realisation: np.ndarray  # standard normals for the body's scatter about its realisation curve
    u_failure: np.ndarray  # uniforms deciding which responses fail (a stream of their own)


def _emulate(params: ResponseParams, protocol: CharacterizationProtocol, beetles: int, seed: int) -> _Emulation:
    rng = np.random.default_rng([seed, 0xF17])
    side, freq, dur, att, lost, zb, wander = [], [], [], [], [], [], []
    elytra_att, elytra_dur = [], set()
    wander_sd = ou_integral_sd(protocol.turn_window_s, params.wander_tau_s)
    for b in range(beetles):
        traits = draw_traits(params, 100_000 + b, population_seed=seed)
        z_sides = correlated_sides(rng.standard_normal(2), params.antenna_side_correlation)
        session = SessionState()
        clock = protocol.settle_s
        for stim in protocol.schedule(rng):
            m = session.register(stim, clock, params, traits)
            if isinstance(stim, AntennaStimulus):
                k = 0 if stim.side.value == "left" else 1
                side.append(k)
                freq.append(stim.frequency_hz)
                dur.append(stim.duration_s)
                att.append(m)
                lost.append(1.0 - float(session.level.mean()))  # as ResponseModel.fatigue, after registering
                zb.append(z_sides[k])
                wander.append(traits.wander_yaw_sd_deg_s * wander_sd)
            elif isinstance(stim, ElytraStimulus):
                elytra_att.append(m)
                elytra_dur.add(stim.duration_s)
            clock += protocol.interval_s
    n = len(side)
    if len(elytra_dur) > 1:
        raise ValueError(f"the fit assumes one elytra train duration per protocol, got {sorted(elytra_dur)}")
    return _Emulation(
        side=np.array(side),
        frequency=np.array(freq),
        duration=np.array(dur),
        bin=np.array([frequency_bin(f) for f in freq]),
        attenuation=np.array(att),
        lost=np.array(lost),
        z_beetle=np.array(zb),
        z_stimulus=rng.standard_normal(n),
        wander_deg=np.array(wander) * rng.standard_normal(n),
        elytra_attenuation=np.array(elytra_att),
        elytra_duration_s=elytra_dur.pop() if elytra_dur else ElytraStimulus.duration_s,
        z_realisation=rng.standard_normal(n),
        u_failure=np.random.default_rng([seed, 0xFA1]).random(n),
    )


def emulated_angles(
    params: ResponseParams,
    emu: _Emulation,
    protocol: CharacterizationProtocol,
    realisation: dict | None = None,
) -> np.ndarray:
    """Signed turning angles (deg) for the emulated stimuli: commanded (the wander alone for a
    missed response, nothing for a stop), then passed through the body's realisation curve
    (``measure_realisation``; identity at the model level)."""
    # Each stimulus's response integrated over the turn window, for the train it was delivered.
    durations, which = np.unique(emu.duration, return_inverse=True)
    integral = np.array(
        [
            train_response_integral(protocol.turn_window_s, params.latency_s, params.rise_tau_s, d, params.decay_tau_s)
            for d in durations
        ]
    )[which]
    sd = np.array(params.response_gain_log_sd)[emu.side]
    a = params.inter_beetle_fraction
    gain = np.exp(math.sqrt(a) * sd * emu.z_beetle - 0.5 * a * sd**2) * np.exp(
        math.sqrt(1 - a) * sd * emu.z_stimulus - 0.5 * (1 - a) * sd**2
    )
    sign = np.where(emu.side == 1, 1.0, -1.0)
    saturated = np.where(  # as ResponseModel.deliver: the fitted rates times yaw_rate_scale
        emu.side == 0,
        params.saturated_yaw_rate(Side.LEFT, emu.frequency),
        params.saturated_yaw_rate(Side.RIGHT, emu.frequency),
    )
    saturated = np.maximum(saturated, 0.0)
    commanded = sign * saturated * gain * emu.attenuation * integral + emu.wander_deg
    # As ResponseModel._answered: the miss first, the stop and the backing in the next slices of
    # the same uniform (with all three at 0 no uniform falls in them). A beetle backing up does
    # not turn: its heading wanders, as in a miss.
    miss, stop, back = failure_chances(params, True, 1.0 + params.failure_fatigue * emu.lost)
    u = emu.u_failure
    failed = np.where((u >= miss) & (u < miss + stop), 0.0, emu.wander_deg)  # a stop: no wander either
    commanded = np.where(u < miss + stop + back, failed, commanded)
    if realisation is None:
        return commanded
    return realise(commanded, realisation) + realisation["residual_sd_deg"] * emu.z_realisation


def cell_stats(side: np.ndarray, bins: np.ndarray, angles: np.ndarray, outlier_sd: float) -> np.ndarray:
    """(8, 2) trimmed mean and SD per (antenna, bin), left bins first."""
    out = np.empty((8, 2))
    for s in (0, 1):
        for k in range(len(FREQUENCY_BINS_HZ)):
            v = angles[(side == s) & (bins == k)]
            m, sd = v.mean(), v.std(ddof=1)
            kept = v[np.abs(v - m) <= outlier_sd * sd]
            out[4 * s + k] = kept.mean(), kept.std(ddof=1)
    return out


def _observed() -> np.ndarray:
    rows = load_table_s1()
    return np.array([[r["mean_deg"], r["sd_deg"]] for r in rows])  # sorted left then right, by bin


def _with_vector(params: ResponseParams, x: np.ndarray) -> ResponseParams:
    """Knot rates as a first value plus non-negative increments (monotone), then the log-SDs."""
    n = len(params.yaw_rate_knots_hz)
    rates = []
    for side in (0, 1):
        v = x[side * n : (side + 1) * n]
        rates.append(tuple(float(r) for r in np.cumsum(np.concatenate([[abs(v[0])], np.abs(v[1:])]))))
    return replace(
        params,
        yaw_rate_deg_s=(rates[0], rates[1]),
        gain_log_sd=(float(abs(x[2 * n])), float(abs(x[2 * n + 1]))),
    )


def _to_vector(params: ResponseParams) -> np.ndarray:
    parts = []
    for rates in params.yaw_rate_deg_s:
        parts.append(np.concatenate([[rates[0]], np.diff(rates)]))
    return np.concatenate([*parts, params.gain_log_sd])


def fit_response(
    params: ResponseParams | None = None,
    protocol: CharacterizationProtocol | None = None,
    beetles: int = 400,
    seed: int = 0,
    realisation: dict | None = None,
    elytra_realisation: float = 1.0,
) -> tuple[ResponseParams, dict]:
    """Fit the response parameters; return them and a report with each cell beside the paper's.

    ``realisation`` is the body's curve from commanded to physics turning angle and
    ``elytra_realisation`` its ratio for the elytra speed gain (``measure_realisation``); with
    them the fit targets what the physics shows.
    """
    params = params or ResponseParams()
    protocol = protocol or CharacterizationProtocol()
    rise_tau = (params.rise_time_s - params.latency_s) / math.log(20.0)
    params = replace(params, rise_tau_s=rise_tau)
    emu = _emulate(params, protocol, beetles, seed)
    observed = _observed()
    n_cell = TABLE_S1_STIMULI / 8
    se = np.stack([observed[:, 1] / math.sqrt(n_cell), observed[:, 1] / math.sqrt(2 * (n_cell - 1))], axis=1)

    def residuals(x: np.ndarray) -> np.ndarray:
        trial = _with_vector(params, x)
        angles = emulated_angles(trial, emu, protocol, realisation)
        stats = cell_stats(emu.side, emu.bin, angles, protocol.outlier_sd)
        return ((stats - observed) / se).ravel()

    # The negative log-likelihood is half the sum of squared standardised residuals.
    result = least_squares(residuals, _to_vector(params), diff_step=1e-3, x_scale="jac")
    fitted = _with_vector(params, result.x)

    # Elytra gain: the protocol's mean speed gain equals Fig. 1F's ~40 mm/s.
    t = np.linspace(0.0, protocol.speed_window_s, 2001)
    shape = train_response(
        t, fitted.latency_s, fitted.elytra_rise_tau_s, emu.elytra_duration_s, fitted.elytra_decay_tau_s
    ).mean()
    elytra_gain = ELYTRA_SPEED_GAIN_MM_S / (shape * float(emu.elytra_attenuation.mean()) * elytra_realisation)
    fitted = replace(fitted, elytra_gain_mm_s=float(elytra_gain))

    stats = cell_stats(emu.side, emu.bin, emulated_angles(fitted, emu, protocol, realisation), protocol.outlier_sd)
    cells = []
    for k, row in enumerate(load_table_s1()):
        cells.append(
            {
                "side": row["side"],
                "freq_low_hz": row["freq_low_hz"],
                "freq_high_hz": row["freq_high_hz"],
                "paper_mean_deg": row["mean_deg"],
                "fit_mean_deg": float(stats[k, 0]),
                "paper_sd_deg": row["sd_deg"],
                "fit_sd_deg": float(stats[k, 1]),
            }
        )
    report = {
        "negative_log_likelihood": 0.5 * float(np.sum(result.fun**2)),
        "converged": bool(result.success),
        "evaluations": int(result.nfev),
        "monte_carlo_beetles": beetles,
        "monte_carlo_stimuli": len(emu.side),
        "seed": seed,
        "realisation": realisation,
        "elytra_realisation": elytra_realisation,
        "cells": cells,
        "rise_tau_s": rise_tau,
        "elytra_gain_mm_s": float(elytra_gain),
        "elytra_mean_attenuation": float(emu.elytra_attenuation.mean()),
        "antenna_mean_attenuation": float(emu.attenuation.mean()),
    }
    return fitted, report


def stored_realisation(path=None) -> tuple[dict, float]:
    """The body's realisation curve and elytra ratio recorded by the last ``beetle-sim fit``."""
    from beetle_sim.model_files import assets_dir

    path = path or assets_dir() / "response_fit.json"
    try:
        report = json.loads(Path(path).read_text())["report"]
        return report["realisation"], float(report["elytra_realisation"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{str(path)!r} holds no realisation curve (regenerate: beetle-sim fit): {err}") from err


def profile_likelihood(
    name: str,
    values: list[float],
    params: ResponseParams | None = None,
    realisation: dict | None = None,
    elytra_realisation: float = 1.0,
    beetles: int = 400,
    seed: int = 0,
    protocol: CharacterizationProtocol | None = None,
) -> list[dict]:
    """How well Table S1 allows each value of an assumed parameter: at each value, refit the
    turning parameters and report the negative log-likelihood. Twice its rise above the lowest
    value's is the likelihood-ratio statistic, χ² with one degree of freedom for a parameter the
    cells inform (exact only as far as the assumed per-cell count, 859/8, is right)."""
    from scipy import stats

    params = params or ResponseParams()
    if name in FITTED_FIELDS or name not in {f.name for f in fields(ResponseParams)}:
        raise ValueError(f"profile parameter must be an assumed ResponseParams field, got {name!r}")
    if not values:
        raise ValueError("profile needs at least one value")
    rows = []
    for value in values:
        _, report = fit_response(
            replace(params, **{name: float(value)}), protocol, beetles, seed, realisation, elytra_realisation
        )
        rows.append(
            {
                "value": float(value),
                "negative_log_likelihood": report["negative_log_likelihood"],
                "cells": report["cells"],
            }
        )
    best = min(r["negative_log_likelihood"] for r in rows)
    for r in rows:
        r["likelihood_ratio"] = 2.0 * (r["negative_log_likelihood"] - best)
        r["p_value"] = float(stats.chi2.sf(r["likelihood_ratio"], 1))
    return rows


def fitted_values(params: ResponseParams) -> dict:
    """The fitted fields, as stored in ``assets/response_fit.json``."""
    return {
        "yaw_rate_deg_s": [list(r) for r in params.yaw_rate_deg_s],
        "gain_log_sd": list(params.gain_log_sd),
        "elytra_gain_mm_s": params.elytra_gain_mm_s,
        "rise_tau_s": params.rise_tau_s,
    }


MEASURES = ("true", "captured")
"""Where the fit's physics stage reads the body's responses (``measure_realisation``)."""

FIT_POPULATION_SEED = 7919
"""Population of the physics stage's beetles: distinct from the characterisation's (seed 0)."""


def realise(commanded: np.ndarray, curve: dict) -> np.ndarray:
    """The body's mean turning angle for a commanded one: an odd cubic in the command."""
    a, b, c = curve["coefficients"]
    x = np.asarray(commanded, dtype=float)
    return a * x + b * x * np.abs(x) + c * x**3


def measure_realisation(
    params: ResponseParams,
    drive_map,
    protocol: CharacterizationProtocol,
    beetles: int,
    seed: int,
    executor=None,
    measure: str = "true",
) -> tuple[dict, float, dict]:
    """How the physics realises commanded responses, on fit-only beetles.

    Turning: E[physics angle | commanded angle] as an odd cubic, least squares over every
    stimulus of both antennae (the body is mirror-symmetric), plus the residual scatter. Large
    commands realise less (the body saturates), so a curve, not one ratio. Elytra: the ratio of
    mean physics to mean commanded speed gain. ``measure`` is where the physics is read: the
    body's true poses (``true``), or the motion capture's filtered trajectory as the paper read
    its own (``captured``, ``protocol.capture``; 2.5), whose lag and lost frames the realisation
    then holds.
    """
    if measure not in MEASURES:
        raise ValueError(f"measure must be one of {MEASURES}, got {measure!r}")
    from beetle_sim.beetle import Beetle
    from beetle_sim.characterization import run_characterization

    beetle = Beetle(population_seed=FIT_POPULATION_SEED, params=params, drive_map=drive_map)
    run = run_characterization(replace(protocol, beetles=beetles), beetle, FIT_POPULATION_SEED, seed, executor)
    captured = measure == "captured"
    physics = np.array(run.captured_angle_deg if captured else run.angle_deg)
    commanded = np.array(run.commanded_angle_deg)
    design = np.stack([commanded, commanded * np.abs(commanded), commanded**3], axis=1)
    coefficients, *_ = np.linalg.lstsq(design, physics, rcond=None)
    curve = {"coefficients": [float(c) for c in coefficients]}
    curve["residual_sd_deg"] = float(np.std(physics - realise(commanded, curve), ddof=3))
    gains = run.captured_elytra_gain_mm_s if captured else run.elytra_gain_mm_s
    elytra = float(np.mean(gains) / np.mean(run.commanded_elytra_gain_mm_s))
    stage = {"beetles": beetles, "stimuli": len(physics), "simulated_s": run.simulated_s, "measure": measure}
    return curve, elytra, stage


def fit_with_physics(
    drive_map,
    params: ResponseParams | None = None,
    protocol: CharacterizationProtocol | None = None,
    beetles: int = 400,
    physics_beetles: int = 48,
    seed: int = 0,
    executor=None,
    rounds: int = 2,
    measure: str = "true",
) -> tuple[ResponseParams, dict]:
    """Fit at the model level, then ``rounds`` times: measure the body's realisation on the
    physics with the current parameters and refit, so that the physics, not the command, matches
    Table S1 and Fig. 1F. Realisation depends on the gains (large turns saturate the body), hence
    the fixed-point rounds."""
    protocol = protocol or CharacterizationProtocol()
    fitted, report = fit_response(params, protocol, beetles, seed)
    history = [{"negative_log_likelihood": report["negative_log_likelihood"], "realisation": None}]
    for _ in range(rounds):
        realisation, elytra, physics = measure_realisation(
            fitted, drive_map, protocol, physics_beetles, seed, executor, measure
        )
        fitted, report = fit_response(params, protocol, beetles, seed, realisation, elytra)
        history.append(
            {
                "negative_log_likelihood": report["negative_log_likelihood"],
                "realisation": realisation,
                "elytra_realisation": elytra,
            }
        )
    report["physics_stage"] = {**physics, "population_seed": FIT_POPULATION_SEED, "rounds": rounds}
    report["history"] = history
    return fitted, report
