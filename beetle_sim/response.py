"""The beetle's "CNS": stimulus history in, desired motion (yaw rate, forward speed) out.

Three layers, each reproducible on its own:

- ``ResponseParams``: the population's parameters. Fields marked *fitted* are set by
  ``beetle-sim fit`` (``assets/response_fit.json``) from Table S1 and the response figures;
  the others are assumptions with their sources, exposed here so they can be varied.
- ``BeetleTraits``: one beetle's individual gains and habits, drawn from the population by
  (population seed, beetle id) alone, so beetle 7 is the same beetle in every experiment.
- ``SessionState``: attenuation over a session (habituation per channel, recovery with rest,
  unresponsiveness after many consecutive stimuli on one antenna); it survives between trials.

``ResponseModel`` runs one trial: it turns delivered stimuli into response kernels and adds the
beetle's free behaviour (speed fluctuations, heading wander, pauses), sampled at the physics
step so that its output does not depend on how the trial is chunked.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np
from scipy.signal import lfilter

from beetle_sim.stimuli import AntennaStimulus, ElytraStimulus, Side, Stimulus
from beetle_sim.validation import check_range

CHANNELS = ("left", "right", "elytra")
ESCAPE_LOG_SD = 1.0
"""Log-SD of the escape bouts' lengths (assumption; ``ResponseParams.escape_median_s``)."""
ANSWERS = ("answered", "woke", "missed", "stopped", "frozen", "escaping", "feigned", "backed")
"""What a beetle did with a stimulus (``ResponseModel.last_answer``, an index into this): answered
it; answered it on waking from a freeze (``woke``); gave no response (``missed``); stopped instead
of turning (antenna only); was deaf to it, lying ``frozen`` in a freeze it did not wake from or
running on in an ``escaping`` bout; for an elytra stimulus, ``feigned`` death; or, for an antenna
stimulus, walked backwards instead of turning (``backed``). Labels of the draws ``deliver`` makes
anyway: recording them changes no result."""
ANSWERED, WOKE, MISSED, STOPPED, FROZEN, ESCAPING, FEIGNED, BACKED = range(len(ANSWERS))
_EVENT_ARRAYS = ("_ev_time", "_ev_dur", "_ev_yaw", "_ev_speed", "_ev_back")
"""``ResponseModel``'s arrays of the responses still acting, one slot per response."""
MAX_REST_S = 86_400.0
"""The longest rest between trials accepted (a day): longer ones are input errors, not sessions."""
FITTED_FIELDS = (
    "yaw_rate_deg_s",
    "gain_log_sd",
    "elytra_gain_mm_s",
    "rise_tau_s",
)


@dataclass(frozen=True)
class ResponseParams:
    """Population parameters of the stimulus responses and of free walking.

    Pairs are (left antenna, right antenna); the left antenna turns the beetle right.
    """

    # -- Antenna turning. Fitted to Table S1 by `beetle-sim fit`; defaults are the fit's start.
    yaw_rate_knots_hz: tuple[float, ...] = (13.0, 20.5, 28.5, 36.5)
    """Frequencies of the graded response's knots: the centres of Table S1's bins."""
    yaw_rate_deg_s: tuple[tuple[float, ...], tuple[float, ...]] = (
        (30.0, 35.0, 40.0, 50.0),
        (30.0, 35.0, 45.0, 55.0),
    )
    """Fitted: saturated contralateral yaw rate (deg/s) at each knot, (left, right) antenna;
    piecewise linear between knots, extended linearly to 10 and 40 Hz, non-decreasing
    (graded response, Fig. 1D-E, S2)."""
    yaw_rate_scale: float = 1.0
    """Multiplies the fitted yaw rates on both sides (1: the characterisation fit). Table S1 was
    measured in the Kp 0.5 navigations (2.5), where the characterisation-fitted beetle turns
    ~30 % less (runs of one-sided stimuli, attenuation, the controller picking high frequencies
    when a beetle has not turned); the behaviour calibration fits this scale to Table S1 as
    measured there. Bracket 0.8-2.0 (assumption)."""
    gain_log_sd: tuple[float, float] = (0.5, 0.6)
    """Fitted: log-SD of the response gain, beetles and stimuli together (Table S1 SDs)."""
    gain_sd_scale: float = 1.0
    """Multiplies the fitted gain log-SDs on both sides (1: the characterisation fit, which has no
    failing responses). A beetle whose responses sometimes fail needs less gain spread for the
    same Table S1 cells: refitted with the prior profile's miss and stop rates and fatigue
    (``tools/refit_under_profile.py prior``), the log-SDs fall from 0.55 / 0.86 to 0.17 / 0.55,
    x 0.30 and x 0.64 (the calibrated profile's rates: x 0.21 and x 0.63). The behaviour
    calibration fits this scale to Table S1 as measured in the navigations, as it does
    ``yaw_rate_scale``. Bracket 0.2-1.0 (from the lowest of those ratios to none; assumption)."""
    inter_beetle_fraction: float = 0.5
    """Assumption: share of that log-variance between beetles (the rest is stimulus to
    stimulus); Table S1 pools both and cannot separate them."""
    antenna_side_correlation: float = 0.0
    """Assumption: correlation of one beetle's left and right antenna gains (log scale, the
    between-beetle part); Table S1 pools beetles and gives no pairing, so 0 draws them
    independently, and 1 makes a beetle's two antennae equally strong."""
    latency_s: float = 0.02
    """Assumption: onset delay of the turn; Fig. 1D shows the rise starting at once."""
    rise_time_s: float = 0.1
    """Fig. 1D, S2: angular speed "rapidly ramps up within the first 100 ms"; 95 % point."""
    rise_tau_s: float = 0.0267
    """Fitted: time constant of the rise, from ``rise_time_s`` and ``latency_s``."""
    decay_tau_s: float = 0.08
    """Assumption: decay of the turn after the train ends (not shown in the paper: Fig. 1D gives the
    rise and the saturated level). A turn that outlasts the 0.6 s window adds to the heading change
    beyond what Table S1 measures. Bracket 0.05-1.0 s (``assets/profiles/prior.json``)."""
    turn_run_mm_per_deg: float = 0.2
    """Assumption: forward speed gained per deg/s of induced turning: "turns with a forward
    run" (3.3; cockroaches, Erickson et al. 2015)."""

    # -- Elytra thrust. Gain fitted to Fig. 1F's ~40 mm/s mean increase.
    elytra_gain_mm_s: float = 50.0
    """Fitted: saturated forward-speed increase under elytra stimulation, mm/s."""
    elytra_rise_tau_s: float = 0.04
    """Assumption: "forward speed quickly rises" (Fig. 1F)."""
    elytra_decay_tau_s: float = 0.5
    """Assumption: the run fades over ~0.5 s after the 200 ms train."""
    elytra_log_sd: float = 0.35
    """Assumption: spread of the elytra response (Fig. 1F shows a wide SD band)."""

    # -- Free behaviour between stimuli ("control-free motion", 3.3). All assumptions.
    free_speed_mm_s: float = 15.0
    """Assumption: no free-walking speed is published for Z. morio; within Table S2's
    controlled speeds (9-24 mm/s, literature.md), which therefore are not fully out of sample."""
    free_speed_log_sd: float = 0.3
    """Assumption: beetle-to-beetle spread of the free speed."""
    speed_fluctuation: float = 0.3
    """Assumption: relative SD of the free speed's slow fluctuations."""
    speed_tau_s: float = 2.0
    """Assumption: correlation time of the speed fluctuations."""
    wander_yaw_sd_deg_s: float = 8.0
    """Assumption: SD of the spontaneous yaw rate (heading wander), deg/s."""
    wander_tau_s: float = 0.5
    """Assumption: correlation time of the wander; curve-walking transitions take 1.7 to > 3 s
    in stick insects (Dürr & Ebeling 2005), spontaneous steering is faster."""
    wander_log_sd: float = 0.3
    """Assumption: beetle-to-beetle spread of the wander strength."""
    turn_bias_sd_deg_s: float = 0.0
    """Beetle-to-beetle SD of a lasting turning bias (deg/s, normal, mean 0; 0: none): each beetle's
    own steering adds a constant yaw rate while it moves, which the controller must keep
    correcting, and which answers no stimulus. Individual, lasting left-right biases in walking
    are common in insects (locomotor handedness); no value for Z. morio is published.
    Assumption, bracket 0-12 deg/s: over Table S1's 0.6 s turn window a bias of b deg/s shifts a
    turn by 0.6 b, and the table's per-bin SDs (7-17 deg) leave room for ~7 deg of it."""
    pause_rate_per_s: float = 1.0 / 40.0
    """Assumption: spontaneous stops ("stopping", Vo Doan et al. 2018) about every 40 s."""
    pause_mean_s: float = 2.0
    """Assumption: mean pause length; any stimulus ends a pause."""

    # -- Attenuation over a session (2.5, Fig. S5). Assumptions: the paper shows the trend only.
    habituation_per_stimulus: float = 0.004
    """Assumption: fractional loss of responsiveness per stimulus on a channel (dual-process
    habituation, literature.md); ~0.6 after the ~120 stimuli per antenna of a 12-trial session."""
    habituation_log_sd: float = 0.4
    """Assumption: beetle-to-beetle spread of the habituation rate."""
    recovery_tau_s: float = 1500.0
    """Assumption: recovery time constant; a 5-minute rest restores ~18 % of the loss
    ("recover partly", Fig. S5)."""
    unilateral_half_count: float = 10.0
    """Assumption: consecutive stimuli on one antenna that halve its response; at 15 the beetle
    is nearly unresponsive (2.5 excluded trials with >= 15 such stimuli)."""
    unilateral_steepness: float = 4.0
    """Assumption: how sharply the response falls around ``unilateral_half_count`` (the Hill
    exponent of 1 / (1 + (count / half)^steepness)); the paper says only "unresponsive" (2.5)."""
    unilateral_reset_s: float = 10.0
    """Assumption: a gap this long without that antenna's stimulus resets the count; so does any
    other stimulus in between (the run must be consecutive, 2.5)."""

    # -- Stop-and-go, immobility and failing responses (issue 12). The defaults switch them off
    # (the ``s1`` profile: a steady walker that always answers); ``assets/profiles/prior.json``
    # sets them to the literature's medians, each with its bracket and source there.
    rest_activity: float = 1.0
    """Free speed and wander of an unstimulated beetle, as a fraction of its stimulated run (1: no
    stop-and-go). Bracket 0-0.6: Table S2's speed ~ 0.3 mm/s + 28.6 mm x stimuli/s (r = 0.71,
    literature.md) leaves almost no progress between stimuli; T. molitor motionless 80 % of the
    time in dry air (Pielou & Gunn 1940)."""
    run_tau_s: float = 3.0
    """Decay time of the run a stimulus starts ("forward runs", 3.3): the beetle's activity falls
    from 1 towards ``rest_activity`` as exp(-t / run_tau_s). Bracket 0.2-10 s: cockroach runs of
    15.6-25.6 cm at 3.9-5.6 cm/s, i.e. ~3-6 s (Erickson et al. 2015), down to a run that ends with
    the stimulus train, as Table S2's ~29 mm per stimulus allows (literature.md)."""
    freeze_rate_per_s: float = 0.0
    """Hazard of a death-feigning-like immobility bout (0: none). Bracket 0-1/60 per s:
    tenebrionid feigning (Miyatake et al. 2004), cockroach immobility with and without
    stimulation (Tran-Ngoc et al. 2023); no rate is published for Z. morio."""
    freeze_median_s: float = 20.0
    """Median freeze length; bracket 5-90 s (T. castaneum short and long feigning lines, Miyatake et al. 2004)."""
    freeze_log_sd: float = 1.2
    """Log-SD of the (lognormal, heavy-tailed) freeze lengths; bracket 0.5-2 (the lines differ 20-fold)."""
    freeze_wake_probability: float = 1.0
    """Chance that a stimulus ends a freeze that is not deep (and is answered); otherwise it meets
    no response. Bracket 0.1-0.8: stimulating a halted cyborg cockroach cut its stop time by 78 %
    (literature.md)."""
    freeze_deep_fraction: float = 0.0
    """Share of freezes that no stimulus ends (0: every freeze can be woken): the beetle answers
    nothing until the bout's own end, "immobility with stimulation" (Tran-Ngoc et al. 2023), a
    failure that can run a trial to its 5-minute time-out. Assumption, bracket 0-0.5:
    stimulating halted cyborg cockroaches left ~22 % of their stop time (literature.md), which a
    per-stimulus wake-up at ``freeze_wake_probability`` alone cannot leave."""
    elytra_feign_probability: float = 0.0
    """Chance an elytra stimulus sets off death feigning instead of a run (0: never): the beetle
    lies still for a bout of median ``feign_median_s`` and, as in a deep freeze, no stimulus ends
    it; the chance grows with the session's fatigue (``failure_fatigue``). Tenebrionid death
    feigning is a response to touch on the body (Miyatake et al. 2004: 7 % vs 86 % of
    *Tribolium castaneum* feigned when touched, by selected line); the elytra electrodes
    stimulate the dorsum. A feigning beetle stays within 25 deg of its target, so it keeps
    receiving elytra stimuli and, unmoved, can reach the 5-minute time-out among the analysed
    trials. Assumption, bracket 0-0.1 per stimulus (no rate for Z. morio is published)."""
    feign_median_s: float = 60.0
    """Median length of a death-feigning bout (lognormal, log-SD ``freeze_log_sd``). Bracket
    5-120 s: selected *T. castaneum* lines feigned ~5 s and > 90 s (Miyatake et al. 2004)."""
    activity_log_sd: float = 0.0
    """Beetle-to-beetle spread (log-SD) of the freeze hazard: feigning is repeatable per individual
    and genetically correlated with locomotor activity (Miyatake et al. 2004, Krams et al. 2014).
    Bracket 0.3-1.2."""
    escape_rate_per_s: float = 0.0
    """Hazard of an escape bout (0: none): the beetle runs on (``escape_speed_mm_s``) and answers
    no stimulus until the bout ends; a misoriented beetle leaves the floor in fewer than 15
    decisions. Bracket 0-1/60 per s: turns "with forward runs", an escape strategy (3.3, Domenici
    et al. 2008); cyborg insects that stop answering (Erickson et al. 2015: ~50 % reliable;
    Sanchez et al. 2015: 60 % repeatability); no rate is published."""
    escape_speed_mm_s: float = 0.0
    """Mean forward speed of an escape run (0: the beetle's free walking speed, as escapes ran
    before this parameter existed); each beetle's own escape speed is scaled as its free speed
    is. An escape is a stimulated run, not a walk: the same beetles' forward speed rises by
    ~40 mm/s under elytra stimulation (Fig. 1F), and stimulated cockroaches ran at 3.9-5.6 cm/s
    (Erickson et al. 2015). Assumption, bracket 39-56 mm/s (those runs; the body reaches
    76 mm/s at full drive, docs/measured.md)."""
    escape_median_s: float = 5.0
    """Median escape-bout length (lognormal, log-SD ``ESCAPE_LOG_SD``); bracket 2-20 s (a run across the
    130 mm between the path and the floor's edge takes ~5-10 s at 15-25 mm/s, 2-3 s at the escape
    speeds of ``escape_speed_mm_s``)."""
    escape_answer_probability: float = 0.0
    """Chance that an escaping beetle answers a stimulus as a walking one would (0: an escape
    answers none, as before this parameter existed). The paper's turns came "with forward runs"
    (3.3): a running beetle still turned; cyborg responses were ~50 % reliable (Erickson et al.
    2015). Assumption, bracket 0-1 (no rate is published)."""
    antenna_miss_probability: float = 0.0
    """Chance an antenna stimulus gives no turn. Bracket 0-0.3: ~50 % of cockroaches responded
    reliably (Erickson et al. 2015), 60 % repeatability (Sanchez et al. 2015); Table S1's SDs hold
    4-14 % turns under 5° (literature.md), which bounds it (``beetle-sim profile``)."""
    antenna_stop_probability: float = 0.0
    """Chance an antenna stimulus makes the beetle stop (a pause of ``pause_mean_s``) instead of
    turning. Bracket 0-0.2: "stopping" under antenna stimulation (Vo Doan et al. 2018)."""
    antenna_backup_probability: float = 0.0
    """Chance an antenna stimulus makes the beetle walk backwards instead of turning (0: never):
    for the stimulus train and its decay (the antenna response's kernel) its forward walk gives
    way to a backward one at ``backup_speed_mm_s``, and it does not turn. "Backward walking" under
    antenna stimulation of *Z. morio* (Vo Doan et al. 2018); raised by the session's fatigue as
    the miss and the stop are. No rate is published: assumption, bracket 0-0.2 (the stop's)."""
    backup_speed_mm_s: float = 15.0
    """Speed of a backward walk set off by an antenna stimulus. Assumption: the free walking pace
    (``free_speed_mm_s``); bracket 5-40 mm/s (Vo Doan et al. 2018 report the behaviour, not its
    speed; the body walks backwards as fast as forwards at the mirrored drive, ``drive_map``)."""
    elytra_miss_probability: float = 0.0
    """Chance an elytra stimulus gives no run; bracket 0-0.3 (as the antenna's)."""
    failure_fatigue: float = 0.0
    """How the session's attenuation raises the failures: freeze hazard and miss/stop chances are
    multiplied by 1 + failure_fatigue x (lost responsiveness, mean over channels), which recovers in
    the rests. Bracket 0-10: Fig. S5A, failures +~23 points from trials 1-4 to 9-12, "recover
    partly" (the trend only)."""

    @property
    def response_gain_log_sd(self) -> tuple[float, float]:
        """The gain log-SDs a beetle is drawn with: the fitted ones times ``gain_sd_scale``."""
        return (self.gain_sd_scale * self.gain_log_sd[0], self.gain_sd_scale * self.gain_log_sd[1])

    def __post_init__(self) -> None:
        value = self.gain_log_sd
        if not isinstance(value, (tuple, list)) or len(value) != 2:
            raise ValueError(f"ResponseParams.gain_log_sd must be a (left, right) pair, got {value!r}")
        object.__setattr__(self, "gain_log_sd", (float(value[0]), float(value[1])))
        for side, sd in zip(("left", "right"), self.gain_log_sd, strict=True):
            check_range(f"ResponseParams.gain_log_sd[{side}]", sd, 0.0, 3.0)
        knots = tuple(float(k) for k in self.yaw_rate_knots_hz)
        if len(knots) < 2 or any(b <= a for a, b in itertools.pairwise(knots)):
            raise ValueError(f"ResponseParams.yaw_rate_knots_hz must increase, got {self.yaw_rate_knots_hz!r}")
        object.__setattr__(self, "yaw_rate_knots_hz", knots)
        rates = self.yaw_rate_deg_s
        if not isinstance(rates, (tuple, list)) or len(rates) != 2 or any(len(r) != len(knots) for r in rates):
            raise ValueError(
                f"ResponseParams.yaw_rate_deg_s must be (left, right), each with {len(knots)} values, got {rates!r}"
            )
        rates = tuple(tuple(float(v) for v in r) for r in rates)
        for side, r in zip(("left", "right"), rates, strict=True):
            for k, v in enumerate(r):
                check_range(f"ResponseParams.yaw_rate_deg_s[{side}][{k}]", v, 0.0, 500.0)
        object.__setattr__(self, "yaw_rate_deg_s", rates)
        scalar_bounds = {
            "inter_beetle_fraction": (0.0, 1.0),
            "antenna_side_correlation": (-1.0, 1.0),
            "latency_s": (0.0, 0.5),
            "rise_time_s": (0.001, 1.0),
            "rise_tau_s": (0.001, 1.0),
            "decay_tau_s": (0.001, 2.0),
            "turn_run_mm_per_deg": (0.0, 5.0),
            "elytra_gain_mm_s": (0.0, 300.0),
            "elytra_rise_tau_s": (0.001, 1.0),
            "elytra_decay_tau_s": (0.001, 10.0),
            "elytra_log_sd": (0.0, 3.0),
            "free_speed_mm_s": (0.0, 100.0),
            "free_speed_log_sd": (0.0, 3.0),
            "speed_fluctuation": (0.0, 2.0),
            "speed_tau_s": (0.01, 100.0),
            "wander_yaw_sd_deg_s": (0.0, 200.0),
            "wander_tau_s": (0.01, 100.0),
            "wander_log_sd": (0.0, 3.0),
            "turn_bias_sd_deg_s": (0.0, 200.0),
            "pause_rate_per_s": (0.0, 10.0),
            "pause_mean_s": (0.01, 600.0),
            "habituation_per_stimulus": (0.0, 0.5),
            "habituation_log_sd": (0.0, 3.0),
            "recovery_tau_s": (1.0, 1e6),
            "unilateral_half_count": (1.0, 1e4),
            "unilateral_steepness": (0.1, 50.0),
            "unilateral_reset_s": (0.1, 1e5),
            "yaw_rate_scale": (0.1, 5.0),
            "rest_activity": (0.0, 1.0),
            "run_tau_s": (0.05, 100.0),
            "freeze_rate_per_s": (0.0, 1.0),
            "freeze_median_s": (0.1, 3600.0),
            "freeze_log_sd": (0.0, 3.0),
            "freeze_wake_probability": (0.0, 1.0),
            "freeze_deep_fraction": (0.0, 1.0),
            "elytra_feign_probability": (0.0, 1.0),
            "feign_median_s": (0.1, 3600.0),
            "escape_rate_per_s": (0.0, 1.0),
            "escape_speed_mm_s": (0.0, 200.0),
            "escape_median_s": (0.1, 600.0),
            "escape_answer_probability": (0.0, 1.0),
            "gain_sd_scale": (0.0, 3.0),
            "activity_log_sd": (0.0, 3.0),
            "antenna_miss_probability": (0.0, 1.0),
            "antenna_stop_probability": (0.0, 1.0),
            "antenna_backup_probability": (0.0, 1.0),
            "backup_speed_mm_s": (0.0, 100.0),
            "elytra_miss_probability": (0.0, 1.0),
            "failure_fatigue": (0.0, 100.0),
        }
        for name, (low, high) in scalar_bounds.items():
            check_range(f"ResponseParams.{name}", getattr(self, name), low, high)
        failing = self.antenna_miss_probability + self.antenna_stop_probability + self.antenna_backup_probability
        if failing > 1.0:
            raise ValueError(
                "ResponseParams.antenna_miss_probability + antenna_stop_probability + antenna_backup_probability "
                f"must be at most 1, got {self.antenna_miss_probability} + {self.antenna_stop_probability} + "
                f"{self.antenna_backup_probability}"
            )

    def saturated_yaw_rate(self, side: Side | str, frequency_hz) -> np.ndarray:
        """Mean saturated contralateral yaw rate (deg/s, unsigned) at a frequency."""
        return self.yaw_rate_scale * graded_rate(
            self.yaw_rate_knots_hz, self.yaw_rate_deg_s[0 if Side(side) is Side.LEFT else 1], frequency_hz
        )

    def with_fit(self, values: dict) -> ResponseParams:
        unknown = set(values) - set(FITTED_FIELDS)
        if unknown:
            raise ValueError(f"fitted parameters must be among {FITTED_FIELDS}, got {sorted(unknown)}")

        def frozen(v):
            return tuple(frozen(x) for x in v) if isinstance(v, list) else v

        return replace(self, **{k: frozen(v) for k, v in values.items()})

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def graded_rate(knots_hz, rates, frequency_hz) -> np.ndarray:
    """Piecewise-linear through (knot, rate), extended linearly past the end knots."""
    knots, rates = np.asarray(knots_hz, dtype=float), np.asarray(rates, dtype=float)
    f = np.asarray(frequency_hz, dtype=float)
    inside = np.interp(f, knots, rates)
    low_slope = (rates[1] - rates[0]) / (knots[1] - knots[0])
    high_slope = (rates[-1] - rates[-2]) / (knots[-1] - knots[-2])
    below = rates[0] + low_slope * (f - knots[0])
    above = rates[-1] + high_slope * (f - knots[-1])
    return np.where(f < knots[0], below, np.where(f > knots[-1], above, inside))


def load_response_params(path: str | Path | None = None, profile: str | None = None, **overrides) -> ResponseParams:
    """Assumptions plus the fitted values in ``path`` (default: the fit in ``assets/`` the profile
    builds on, ``response_fit.json`` or ``response_fit_captured.json``), the ``profile``'s values
    on top (``beetle_sim.profiles``; default ``calibrated``), then ``overrides``."""
    from beetle_sim.model_files import assets_dir
    from beetle_sim.profiles import DEFAULT_PROFILE, load_profile

    chosen = load_profile(profile or DEFAULT_PROFILE)
    path = Path(path) if path is not None else assets_dir() / chosen.fit
    if not path.is_file():
        raise FileNotFoundError(f"fitted response parameters {str(path)!r} not found (regenerate: beetle-sim fit)")
    try:
        fitted = json.loads(path.read_text())["fitted"]
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{str(path)!r} is not a beetle-sim fit file (no 'fitted' object): {err}") from err
    params = ResponseParams().with_fit(fitted)
    unknown = set(overrides) - {f.name for f in fields(ResponseParams)}
    if unknown:
        raise ValueError(f"unknown ResponseParams fields {sorted(unknown)}")
    return replace(params, **{**chosen.overrides, **overrides})


def lognormal_unit(rng: np.random.Generator, log_sd: float, size=None) -> np.ndarray:
    """Lognormal multipliers with mean 1 and the given log-SD."""
    return lognormal_from_normal(rng.standard_normal(size), log_sd)


def lognormal_from_normal(z, log_sd: float):
    """The mean-1 lognormal multiplier of log-SD ``log_sd`` for the standard normal ``z``."""
    return np.exp(log_sd * z - 0.5 * log_sd**2)


def correlated_sides(z: np.ndarray, rho: float) -> tuple[float, float]:
    """Two independent standard normals -> (left, right) standard normals with correlation rho."""
    return float(z[0]), float(rho * z[0] + math.sqrt(1.0 - rho * rho) * z[1])


@dataclass(frozen=True)
class BeetleTraits:
    """One beetle's individual parameters, drawn by ``draw_traits``."""

    beetle_id: int
    antenna_gain: tuple[float, float]
    """Multipliers of the (left, right) antenna's turning response."""
    elytra_gain: float
    free_speed_mm_s: float
    wander_yaw_sd_deg_s: float
    habituation_per_stimulus: float
    freeze_rate_per_s: float = 0.0
    """This beetle's immobility hazard (``ResponseParams.freeze_rate_per_s`` x its activity)."""
    turn_bias_deg_s: float = 0.0
    """This beetle's lasting turning bias (``ResponseParams.turn_bias_sd_deg_s``)."""


def draw_traits(params: ResponseParams, beetle_id: int, population_seed: int = 0) -> BeetleTraits:
    """The beetle ``beetle_id`` of the population ``population_seed``: same arguments, same beetle."""
    if isinstance(beetle_id, bool) or not isinstance(beetle_id, (int, np.integer)) or beetle_id < 0:
        raise ValueError(f"beetle_id must be an integer >= 0, got {beetle_id!r}")
    rng = np.random.default_rng([int(population_seed), int(beetle_id), 0xBEE7])
    inter = [math.sqrt(params.inter_beetle_fraction) * sd for sd in params.response_gain_log_sd]
    z_left, z_right = correlated_sides(rng.standard_normal(2), params.antenna_side_correlation)
    left, right = (float(lognormal_from_normal(z, sd)) for sd, z in zip(inter, (z_left, z_right), strict=True))
    return BeetleTraits(
        beetle_id=int(beetle_id),
        antenna_gain=(left, right),
        elytra_gain=float(lognormal_unit(rng, math.sqrt(params.inter_beetle_fraction) * params.elytra_log_sd)),
        free_speed_mm_s=params.free_speed_mm_s * float(lognormal_unit(rng, params.free_speed_log_sd)),
        wander_yaw_sd_deg_s=params.wander_yaw_sd_deg_s * float(lognormal_unit(rng, params.wander_log_sd)),
        habituation_per_stimulus=min(
            0.5, params.habituation_per_stimulus * float(lognormal_unit(rng, params.habituation_log_sd))
        ),
        # Drawn last, in the order they were added, so the traits above each are those of a
        # population without it.
        freeze_rate_per_s=params.freeze_rate_per_s * float(lognormal_unit(rng, params.activity_log_sd)),
        turn_bias_deg_s=params.turn_bias_sd_deg_s * float(rng.standard_normal()),
    )


CHANNEL_INDEX = {name: k for k, name in enumerate(CHANNELS)}
NO_SIDE = -1
"""``SessionState.unilateral_side`` when no antenna run is under way."""


def stimulus_channel(stimulus: Stimulus) -> int:
    """The session channel a stimulus acts on: 0 left antenna, 1 right antenna, 2 elytra."""
    return CHANNEL_INDEX[stimulus.side.value] if isinstance(stimulus, AntennaStimulus) else CHANNEL_INDEX["elytra"]


class SessionState:
    """Attenuation of K beetles over their sessions; carried from trial to trial.

    Arrays over a leading batch axis K (one row a beetle; ``SessionState()`` is K = 1 and
    answers the one-beetle questions: ``responsiveness``, ``register``, ``to_dict``).
    ``clock_s`` is session time: trials and rests advance it, and recovery acts on the gaps.
    """

    def __init__(self, num: int = 1):
        self.num = int(num)
        self.clock_s = np.zeros(self.num)
        self.level = np.ones((self.num, len(CHANNELS)))
        """Responsiveness per beetle and channel (left, right, elytra)."""
        self.last_stimulus_s = np.full((self.num, len(CHANNELS)), -np.inf)
        self.unilateral_side = np.full(self.num, NO_SIDE)
        self.unilateral_count = np.zeros(self.num, dtype=int)
        self.delivered = np.zeros(self.num, dtype=int)

    def clear(self, rows) -> None:
        """Start new sessions in ``rows``: no attenuation, no history."""
        self.clock_s[rows], self.level[rows], self.last_stimulus_s[rows] = 0.0, 1.0, -np.inf
        self.unilateral_side[rows], self.unilateral_count[rows], self.delivered[rows] = NO_SIDE, 0, 0

    def recover_to(self, clock_s, params: ResponseParams, rows=None) -> None:
        """Let every channel of ``rows`` (default all) recover towards full responsiveness until ``clock_s``."""
        rows = slice(None) if rows is None else rows
        clock = np.broadcast_to(np.asarray(clock_s, dtype=float), self.clock_s[rows].shape)
        gap = clock - self.clock_s[rows]
        if np.any(gap < -1e-9):
            raise ValueError(f"session time cannot go back: {clock} < {self.clock_s[rows]}")
        keep = np.exp(-np.maximum(gap, 0.0) / params.recovery_tau_s)
        self.level[rows] = 1.0 - (1.0 - self.level[rows]) * keep[..., None]
        self.clock_s[rows] = np.maximum(self.clock_s[rows], clock)

    def rest(self, seconds, params: ResponseParams, rows=None) -> None:
        """Rest ``rows`` (default all) for ``seconds`` (finite, >= 0, at most a day)."""
        values = np.atleast_1d(np.asarray(seconds, dtype=float))
        if not np.all(np.isfinite(values) & (values >= 0) & (values <= MAX_REST_S)):
            raise ValueError(f"rest_s must be a number of seconds in [0, {MAX_REST_S:g}], got {seconds!r}")
        rows = slice(None) if rows is None else rows
        self.recover_to(self.clock_s[rows] + np.asarray(seconds, dtype=float), params, rows)

    def register_many(self, rows, channels, clock_s, params: ResponseParams, habituation) -> np.ndarray:
        """Account for one stimulus on each of ``rows`` (distinct), on ``channels`` at ``clock_s``;
        return each stimulus's response multiplier (the attenuation it meets)."""
        rows, channels = np.asarray(rows, dtype=int), np.asarray(channels, dtype=int)
        clock = np.asarray(clock_s, dtype=float)
        self.recover_to(clock, params, rows)
        multiplier = self.level[rows, channels]
        antenna = channels != CHANNEL_INDEX["elytra"]
        recent = clock - self.last_stimulus_s[rows, channels] < params.unilateral_reset_s
        same = (self.unilateral_side[rows] == channels) & recent
        count = np.where(same, self.unilateral_count[rows] + 1, 1)
        block = 1.0 / (1.0 + (count / params.unilateral_half_count) ** params.unilateral_steepness)
        multiplier = np.where(antenna, multiplier * block, multiplier)
        # "Consecutive" stimuli on one antenna (2.5) are consecutive in the delivered sequence:
        # an elytra stimulus in between breaks the run, as in the exclusion rule.
        self.unilateral_side[rows] = np.where(antenna, channels, NO_SIDE)
        self.unilateral_count[rows] = np.where(antenna, count, 0)
        self.level[rows, channels] *= 1.0 - np.asarray(habituation, dtype=float)
        self.last_stimulus_s[rows, channels] = clock
        self.delivered[rows] += 1
        return multiplier

    # -- One beetle (K = 1, or row ``k``).
    def register(self, stimulus: Stimulus, clock_s: float, params: ResponseParams, traits: BeetleTraits) -> float:
        """Account for a stimulus delivered to beetle 0 at ``clock_s``; return its response multiplier."""
        m = self.register_many([0], [stimulus_channel(stimulus)], [clock_s], params, [traits.habituation_per_stimulus])
        return float(m[0])

    @property
    def responsiveness(self) -> dict[str, float]:
        """Beetle 0's responsiveness per channel."""
        return {name: float(self.level[0, k]) for k, name in enumerate(CHANNELS)}

    @property
    def stimuli_delivered(self) -> int:
        return int(self.delivered[0])

    def to_dict(self, k: int = 0) -> dict:
        """Beetle ``k``'s session as JSON-ready numbers (``-inf`` for a channel never stimulated)."""
        side = int(self.unilateral_side[k])
        return {
            "clock_s": float(self.clock_s[k]),
            "last_stimulus_s": {name: float(self.last_stimulus_s[k, j]) for j, name in enumerate(CHANNELS)},
            "responsiveness": {name: float(self.level[k, j]) for j, name in enumerate(CHANNELS)},
            "unilateral_side": None if side == NO_SIDE else CHANNELS[side],
            "unilateral_count": int(self.unilateral_count[k]),
            "stimuli_delivered": int(self.delivered[k]),
        }

    def load(self, k: int, data: dict) -> None:
        """Set beetle ``k``'s session from ``to_dict``'s output (exact: floats round-trip through JSON)."""
        try:
            self.clock_s[k] = float(data["clock_s"])
            self.delivered[k] = int(data["stimuli_delivered"])
            self.level[k] = [float(data["responsiveness"][name]) for name in CHANNELS]
            self.last_stimulus_s[k] = [float(data["last_stimulus_s"][name]) for name in CHANNELS]
            side = data["unilateral_side"]
            self.unilateral_side[k] = NO_SIDE if side is None else CHANNEL_INDEX[side]
            self.unilateral_count[k] = int(data["unilateral_count"])
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f"not a beetle-sim session record: {err!r}") from err

    @classmethod
    def from_dict(cls, data: dict) -> SessionState:
        """A one-beetle session from ``to_dict``'s output."""
        state = cls(1)
        state.load(0, data)
        return state


def failure_chances(params: ResponseParams, antenna, fatigue) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each stimulus's chances of a miss, a stop and a backward walk (the last two an antenna's
    only), times the session's ``fatigue``: consecutive slices of one uniform number, [0, miss)
    missed, then stopped, then backed. ``ResponseModel`` draws them, ``fit.emulated_angles``
    emulates them."""
    p = params
    miss = np.minimum(np.where(antenna, p.antenna_miss_probability, p.elytra_miss_probability) * fatigue, 1.0)
    stop = np.where(antenna, np.minimum(p.antenna_stop_probability * fatigue, 1.0 - miss), 0.0)
    back = np.where(antenna, np.minimum(p.antenna_backup_probability * fatigue, 1.0 - miss - stop), 0.0)
    return miss, stop, back


def train_response(t: np.ndarray, latency_s: float, rise_tau_s: float, duration_s: float, decay_tau_s: float):
    """Unit response to a train starting at t = 0: rise during the train, decay after it."""
    u = np.asarray(t, dtype=float) - latency_s
    on = np.clip(u, 0.0, duration_s)
    level = 1.0 - np.exp(-on / rise_tau_s)
    after = np.maximum(u - duration_s, 0.0)
    return np.where(u < 0.0, 0.0, level * np.exp(-after / decay_tau_s))


def train_response_integral(window_s: float, latency_s, rise_tau_s, duration_s, decay_tau_s) -> float:
    """∫₀^window of ``train_response`` dt, in closed form (s)."""
    u = window_s - latency_s
    if u <= 0:
        return 0.0
    on = min(u, duration_s)
    rising = on - rise_tau_s * (1.0 - math.exp(-on / rise_tau_s))
    peak = 1.0 - math.exp(-duration_s / rise_tau_s)
    falling = 0.0 if u <= duration_s else peak * decay_tau_s * (1.0 - math.exp(-(u - duration_s) / decay_tau_s))
    return rising + falling


@dataclass(frozen=True)
class StimulusEvent:
    """A delivered stimulus as the beetle will answer it."""

    time_s: float
    stimulus: Stimulus
    yaw_amplitude_deg_s: float
    """Signed saturated yaw rate of this response (0 for elytra)."""
    speed_amplitude_mm_s: float
    """Saturated forward-speed increase of this response (elytra), mm/s."""


class ResponseModel:
    """The trials of K beetles at once: delivered stimuli and free behaviour -> desired motion.

    Row k is one beetle's trial: its traits (``set_traits``), its random streams (``start_trial``:
    one stream per process, so the output does not depend on how a trial is chunked, nor on the
    other rows) and its responses still acting. Every method takes the rows it acts on, so a
    batch can advance some trials while others wait.
    """

    def __init__(self, params: ResponseParams, session: SessionState, dt: float):
        self.params, self.session, self.dt = params, session, float(dt)
        k = session.num
        self.num = k
        p = params
        self.beetle_id = np.zeros(k, dtype=int)
        self.antenna_gain = np.ones((k, 2))
        self.elytra_gain = np.ones(k)
        self.free_speed = np.full(k, p.free_speed_mm_s)
        self.wander_sd = np.full(k, p.wander_yaw_sd_deg_s)
        self.habituation = np.full(k, p.habituation_per_stimulus)
        self.freeze_rate = np.full(k, p.freeze_rate_per_s)
        self.turn_bias = np.zeros(k)
        self.traits: list[BeetleTraits | None] = [None] * k
        self._streams: list[tuple[np.random.Generator, ...] | None] = [None] * k
        self.time_s = np.zeros(k)
        self.trial_start_clock_s = np.zeros(k)
        self._speed_state, self._wander_state = np.zeros(k), np.zeros(k)
        self._paused = np.zeros(k, dtype=bool)
        self._next_switch_s = np.full(k, np.inf)
        self._frozen = np.zeros(k, dtype=bool)
        self._deep = np.zeros(k, dtype=bool)
        """Whether each row's freeze (while ``_frozen``) is one that no stimulus ends."""
        self._freeze_switch_s = np.full(k, np.inf)
        self._escaping = np.zeros(k, dtype=bool)
        self._escape_switch_s = np.full(k, np.inf)
        self._steps_done = np.zeros(k, dtype=np.int64)
        self._run_start_step = np.zeros(k, dtype=np.int64)
        """The step at which each row's last answered stimulus (or its trial) started a run (counted
        in steps, so that the run's decay is the same floats however the trial is chunked)."""
        self._speed_keep = math.exp(-dt / p.speed_tau_s)
        self._wander_keep = math.exp(-dt / p.wander_tau_s)
        self._horizon = 10.0 * max(p.decay_tau_s, p.elytra_decay_tau_s) + p.latency_s
        # Responses still acting, oldest first per row: onset, train length, amplitudes.
        self._slots = 4
        self._ev_time = np.zeros((k, self._slots))
        self._ev_dur = np.zeros((k, self._slots))
        self._ev_yaw = np.zeros((k, self._slots))
        self._ev_speed = np.zeros((k, self._slots))
        self._ev_back = np.zeros((k, self._slots), dtype=bool)
        """Whether each response is a backward walk (``antenna_backup_probability``)."""
        self._ev_n = np.zeros(k, dtype=int)
        self.last_answer = np.full(k, -1)
        """Each row's answer to its last stimulus, an index into ``ANSWERS`` (-1: none yet)."""

    def set_traits(self, k: int, traits: BeetleTraits) -> None:
        """Row ``k`` is the beetle ``traits`` describes."""
        self.traits[k] = traits
        self.beetle_id[k] = traits.beetle_id
        self.antenna_gain[k] = traits.antenna_gain
        self.elytra_gain[k] = traits.elytra_gain
        self.free_speed[k] = traits.free_speed_mm_s
        self.wander_sd[k] = traits.wander_yaw_sd_deg_s
        self.habituation[k] = traits.habituation_per_stimulus
        self.freeze_rate[k] = traits.freeze_rate_per_s
        self.turn_bias[k] = traits.turn_bias_deg_s

    def start_trial(self, k: int, rng: np.random.Generator) -> None:
        """Start row ``k``'s trial now (its session clock), its random streams from ``rng``."""
        # stimulus gains, speed, wander, pauses, freezes, failed responses, escapes, death
        # feigning, answers during escapes (each as before the later ones existed: spawn's
        # children do not depend on how many are taken)
        streams = rng.spawn(9)
        self._streams[k] = streams
        self.trial_start_clock_s[k] = self.session.clock_s[k]
        self._speed_state[k] = float(streams[1].standard_normal())
        self._wander_state[k] = float(streams[2].standard_normal())
        self._paused[k] = False
        self._next_switch_s[k] = self._walking_bout(k)
        self.time_s[k] = 0.0
        self._ev_n[k] = 0
        self._steps_done[k] = self._run_start_step[k] = 0  # being placed at the origin starts it off
        self._frozen[k] = self._deep[k] = False
        self._freeze_switch_s[k] = self._mobile_bout(k)
        self._escaping[k] = False
        self._escape_switch_s[k] = self._calm_bout(k)

    def _until_onset(self, k: int, rate: float, stream: int, fatigue=None) -> float:
        """Time until row ``k``'s next bout of a kind with hazard ``rate`` x its fatigue now
        (memoryless: redrawn whenever the hazard changes), from random stream ``stream``
        (``fatigue``: the row's ``fatigue``, when the caller has it)."""
        rate *= float(self.fatigue(k) if fatigue is None else fatigue)
        return math.inf if rate <= 0 else float(self._streams[k][stream].exponential(1.0 / rate))

    def _lognormal_bout(self, k: int, median_s: float, log_sd: float, stream: int) -> float:
        return float(median_s * math.exp(log_sd * self._streams[k][stream].standard_normal()))

    def _mobile_bout(self, k: int, fatigue=None) -> float:
        return self._until_onset(k, self.freeze_rate[k], 4, fatigue)

    def _freeze_bout(self, k: int) -> float:
        """A freeze's length, and whether it is deep (drawn only when deep freezes exist, so that
        without them the stream is what it was before they did)."""
        fraction = self.params.freeze_deep_fraction
        self._deep[k] = fraction > 0 and bool(self._streams[k][4].random() < fraction)
        return self._lognormal_bout(k, self.params.freeze_median_s, self.params.freeze_log_sd, 4)

    def _calm_bout(self, k: int, fatigue=None) -> float:
        return self._until_onset(k, self.params.escape_rate_per_s, 6, fatigue)

    def _escape_bout(self, k: int) -> float:
        return self._lognormal_bout(k, self.params.escape_median_s, ESCAPE_LOG_SD, 6)

    def _walking_bout(self, k: int) -> float:
        rate = self.params.pause_rate_per_s
        return math.inf if rate <= 0 else float(self._streams[k][3].exponential(1.0 / rate))

    def _pause_bout(self, k: int) -> float:
        return float(self._streams[k][3].exponential(self.params.pause_mean_s))

    def fatigue(self, rows) -> np.ndarray:
        """The failure multiplier of ``rows``: 1 + failure_fatigue x their mean lost responsiveness."""
        return 1.0 + self.params.failure_fatigue * (1.0 - self.session.level[rows].mean(axis=-1))

    def deliver(self, rows, stimuli: list[Stimulus]) -> tuple[np.ndarray, np.ndarray]:
        """Register one stimulus on each of ``rows`` now; return the responses' signed saturated
        yaw rates (deg/s) and forward-speed increases (mm/s)."""
        rows = np.asarray(rows, dtype=int)
        p = self.params
        for stimulus in stimuli:
            if not isinstance(stimulus, (AntennaStimulus, ElytraStimulus)):
                raise ValueError(
                    f"stimulus must be an AntennaStimulus or ElytraStimulus, got {type(stimulus).__name__}"
                )
        channels = np.array([stimulus_channel(s) for s in stimuli], dtype=int)
        multiplier = self.session.register_many(
            rows, channels, self.trial_start_clock_s[rows] + self.time_s[rows], p, self.habituation[rows]
        )
        antenna = channels < 2
        fatigue = self.fatigue(rows)  # after the registration: the attenuation it leaves
        intra_sd = np.where(
            antenna,
            math.sqrt(1.0 - p.inter_beetle_fraction) * np.asarray(p.response_gain_log_sd)[np.minimum(channels, 1)],
            math.sqrt(1.0 - p.inter_beetle_fraction) * p.elytra_log_sd,
        )
        z = np.array([self._streams[k][0].standard_normal() for k in rows])
        variation = lognormal_from_normal(z, intra_sd)
        answered, backing = self._answered(rows, antenna, fatigue)
        feigned = self._feign(rows, ~antenna & answered, fatigue)
        answered &= ~feigned
        self.last_answer[rows[feigned]] = FEIGNED
        side = np.minimum(channels, 1)
        frequency = np.array([s.frequency_hz if isinstance(s, AntennaStimulus) else 0.0 for s in stimuli])
        sign = np.array([s.turn_sign if isinstance(s, AntennaStimulus) else 0.0 for s in stimuli])
        rate = np.where(
            side == 0, p.saturated_yaw_rate(Side.LEFT, frequency), p.saturated_yaw_rate(Side.RIGHT, frequency)
        )
        yaw = np.where(
            antenna & answered,
            sign * np.maximum(rate, 0.0) * (self.antenna_gain[rows, side] * variation * multiplier),
            0.0,
        )
        speed = np.where(
            antenna | ~answered, 0.0, p.elytra_gain_mm_s * (self.elytra_gain[rows] * variation * multiplier)
        )
        self._store(rows, np.array([s.duration_s for s in stimuli]), yaw, speed, backing)
        self._run_start_step[rows[answered]] = self._steps_done[rows[answered]]
        woken = rows[self._paused[rows] & (answered | backing)]
        for k in woken:  # an answered stimulus (or a backward walk) startles a resting beetle into walking
            self._paused[k] = False
            self._next_switch_s[k] = self.time_s[k] + self._walking_bout(k)
        for j in np.flatnonzero(~self._frozen[rows]):  # the session's fatigue moved the freeze hazard
            k = rows[j]
            self._freeze_switch_s[k] = self.time_s[k] + self._mobile_bout(k, fatigue[j])
        for j in np.flatnonzero(~self._escaping[rows]):  # and the escape hazard
            k = rows[j]
            self._escape_switch_s[k] = self.time_s[k] + self._calm_bout(k, fatigue[j])
        return yaw, speed

    def _answered(self, rows: np.ndarray, antenna: np.ndarray, fatigue: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which of the stimuli on ``rows`` the beetles answer, and which set off a backward walk
        instead: a frozen beetle wakes (or not; never from a deep freeze), an escaping one answers
        none; a response may miss, or an antenna stimulus stop the beetle instead (then it pauses)
        or make it back up. The miss, the stop and the backing take consecutive slices of one
        uniform number, so without backing every outcome is what it was before it existed.
        ``fatigue``: the rows' ``fatigue``. Each row's outcome is labelled in ``last_answer``."""
        p = self.params
        u = np.array([self._streams[k][5].random(2) for k in rows]).reshape(len(rows), 2)
        miss, stop, back = failure_chances(p, antenna, fatigue)
        frozen = self._frozen[rows]
        waking = frozen & ~self._deep[rows] & (u[:, 1] < p.freeze_wake_probability)
        for k in rows[waking]:
            self._frozen[k] = False
        deaf = (frozen & ~waking) | (self._escaping[rows] & ~self._escape_answers(rows))
        stopped = ~deaf & (u[:, 0] >= miss) & (u[:, 0] < miss + stop)
        for k in rows[stopped]:
            self._paused[k] = True
            self._next_switch_s[k] = self.time_s[k] + self._pause_bout(k)
        backing = ~deaf & (u[:, 0] >= miss + stop) & (u[:, 0] < miss + stop + back)
        self.last_answer[rows] = np.select(
            [frozen & ~waking, deaf, stopped, u[:, 0] < miss, backing, waking],
            [FROZEN, ESCAPING, STOPPED, MISSED, BACKED, WOKE],
            ANSWERED,
        )
        return ~deaf & (u[:, 0] >= miss + stop + back), backing

    def _escape_answers(self, rows: np.ndarray) -> np.ndarray:
        """Which of ``rows`` would answer a stimulus if escaping (``escape_answer_probability``);
        drawn from a stream of its own, only for the escaping rows and only when the chance is
        neither 0 nor 1, so that at 0 (every profile before it) nothing else changes."""
        q = self.params.escape_answer_probability
        answers = np.full(len(rows), q >= 1.0)
        if 0.0 < q < 1.0:
            for j in np.flatnonzero(self._escaping[rows]):
                answers[j] = self._streams[rows[j]][8].random() < q
        return answers

    def _feign(self, rows: np.ndarray, eligible: np.ndarray, fatigue: np.ndarray) -> np.ndarray:
        """Which of the ``eligible`` stimuli on ``rows`` (the answered elytra ones) set off death
        feigning: those beetles lie still from now, deep (no stimulus ends it). Drawn from its own
        stream, and only when feigning exists, so that without it nothing else changes."""
        p = self.params
        feigning = np.zeros(len(rows), dtype=bool)
        if p.elytra_feign_probability <= 0:
            return feigning
        chance = np.minimum(p.elytra_feign_probability * fatigue, 1.0)
        for j in np.flatnonzero(eligible):
            k = rows[j]
            if self._streams[k][7].random() < chance[j]:
                feigning[j] = self._frozen[k] = self._deep[k] = True
                self._freeze_switch_s[k] = self.time_s[k] + self._lognormal_bout(
                    k, p.feign_median_s, p.freeze_log_sd, 7
                )
        return feigning

    def _store(self, rows, duration, yaw, speed, back) -> None:
        if np.any(self._ev_n[rows] >= self._slots):
            self._compact()
            if np.any(self._ev_n[rows] >= self._slots):
                pad = ((0, 0), (0, self._slots))
                for name in _EVENT_ARRAYS:
                    setattr(self, name, np.pad(getattr(self, name), pad))
                self._slots *= 2
        slot = self._ev_n[rows]
        self._ev_time[rows, slot], self._ev_dur[rows, slot] = self.time_s[rows], duration
        self._ev_yaw[rows, slot], self._ev_speed[rows, slot] = yaw, speed
        self._ev_back[rows, slot] = back
        self._ev_n[rows] += 1

    def _expired(self) -> np.ndarray:
        """Responses that no longer act from the next step on (they never act again)."""
        since = (self.time_s + self.dt)[:, None] - self._ev_time
        return since > self._ev_dur + self._horizon

    def _compact(self) -> None:
        keep = ~self._expired() & (np.arange(self._slots)[None, :] < self._ev_n[:, None])
        order = np.argsort(~keep, axis=1, kind="stable")
        for name in _EVENT_ARRAYS:
            setattr(self, name, np.take_along_axis(getattr(self, name), order, axis=1))
        self._ev_n = keep.sum(axis=1)

    @staticmethod
    def _ou(streams, noise_sd: float, keep: float, state: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Exact unit-variance Ornstein-Uhlenbeck steps per row, each continuing from its state."""
        noise = np.zeros((len(steps), int(steps.max())))
        for j, (rng, n) in enumerate(zip(streams, steps.tolist(), strict=True)):
            rng.standard_normal(out=noise[j, :n])
        noise *= noise_sd
        values, _ = lfilter([1.0], [1.0, -keep], noise, axis=1, zi=(keep * state)[:, None])
        return values

    @staticmethod
    def _two_state_mask(rows, times, steps, state, switch_s, bout_in, bout_out) -> np.ndarray:
        """True where a row is in the state that ``state`` flags (e.g. paused) over ``times``:
        the state flips at ``switch_s``, and each flip draws the next bout (``bout_in(k)`` when
        the state starts, ``bout_out(k)`` when it ends). ``state`` and ``switch_s`` advance."""
        inside = np.repeat(state[rows, None], times.shape[1], axis=1)
        ends = times[np.arange(len(rows)), steps - 1]
        for j in np.flatnonzero(switch_s[rows] <= ends):
            k, t = rows[j], times[j, : steps[j]]
            inside[j] = False
            start = t[0]
            while True:
                if state[k]:
                    inside[j, : steps[j]][(t >= start) & (t < switch_s[k])] = True
                if switch_s[k] > ends[j]:
                    break
                start = switch_s[k]
                state[k] = not state[k]
                switch_s[k] = start + (bout_in(k) if state[k] else bout_out(k))
        return inside

    def _walking_mask(self, rows: np.ndarray, times: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """False where the beetle pauses; walking and pausing bouts alternate (exponential)."""
        paused = self._two_state_mask(
            rows, times, steps, self._paused, self._next_switch_s, self._pause_bout, self._walking_bout
        )
        return ~paused

    def _frozen_mask(self, rows: np.ndarray, times: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """True where the beetle is immobile (a freeze: lognormal bouts at a hazard)."""
        return self._two_state_mask(
            rows, times, steps, self._frozen, self._freeze_switch_s, self._freeze_bout, self._mobile_bout
        )

    def _escaping_mask(self, rows: np.ndarray, times: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """True where the beetle escapes (runs on, answering nothing: lognormal bouts at a hazard)."""
        return self._two_state_mask(
            rows, times, steps, self._escaping, self._escape_switch_s, self._escape_bout, self._calm_bout
        )

    def advance(self, rows, steps) -> tuple[np.ndarray, np.ndarray]:
        """Desired yaw rate (deg/s) and forward speed (mm/s), (m, max steps), for the next
        ``steps[j]`` body steps of each row; a row's values past its steps are padding.
        The rows' sessions recover over the time walked."""
        rows, steps = np.asarray(rows, dtype=int), np.asarray(steps, dtype=int)
        if np.any(steps < 1):
            raise ValueError(f"steps must be >= 1 body step each, got {steps.tolist()}")
        p = self.params
        m, n = len(rows), int(steps.max())
        times = self.time_s[rows, None] + self.dt * np.arange(1, n + 1)
        last = np.arange(m), steps - 1
        streams = [self._streams[k] for k in rows]
        speed_noise, wander = (  # the speed fluctuation (stream 1) and the heading wander (stream 2)
            self._ou([s[i] for s in streams], math.sqrt(1.0 - keep**2), keep, state[rows], steps)
            for i, keep, state in ((1, self._speed_keep, self._speed_state), (2, self._wander_keep, self._wander_state))
        )
        self._speed_state[rows], self._wander_state[rows] = speed_noise[last], wander[last]
        walking = self._walking_mask(rows, times, steps)
        frozen = self._frozen_mask(rows, times, steps)
        escaping = self._escaping_mask(rows, times, steps)
        # Stop-and-go: a run started by the last answered stimulus decays to the resting activity;
        # an escaping beetle runs on at full activity, through pauses.
        since_run = self.dt * (self._steps_done[rows, None] - self._run_start_step[rows, None] + np.arange(1, n + 1))
        activity = p.rest_activity + (1.0 - p.rest_activity) * np.exp(-since_run / p.run_tau_s)
        moving = np.where(escaping, 1.0, walking * activity)
        pace = moving  # an escape runs at the escape speed (wandering as a walk at full activity does)
        if p.escape_speed_mm_s > 0:
            pace = np.where(escaping, p.escape_speed_mm_s / p.free_speed_mm_s, moving)
        speed = self.free_speed[rows, None] * np.maximum(1.0 + p.speed_fluctuation * speed_noise, 0.0) * pace
        yaw = self.wander_sd[rows, None] * wander * moving
        if p.turn_bias_sd_deg_s > 0:  # the beetle's own lasting bias, while it moves
            yaw = yaw + self.turn_bias[rows, None] * moving
        induced = np.zeros((m, n))
        # Responses still acting at the first step, oldest first; each slot one kind of response.
        ev_time, ev_dur = self._ev_time[rows], self._ev_dur[rows]
        live = (times[:, :1] - ev_time <= ev_dur + self._horizon) & (
            np.arange(self._slots)[None, :] < self._ev_n[rows, None]
        )
        order = np.argsort(~live, axis=1, kind="stable")
        r = np.arange(m)[:, None]
        live, ev_time, ev_dur = live[r, order], ev_time[r, order], ev_dur[r, order]
        ev_yaw, ev_speed = self._ev_yaw[rows][r, order], self._ev_speed[rows][r, order]
        ev_back = self._ev_back[rows][r, order]
        # The live responses only, slot by slot (each slot's rows in order), shaped in one call:
        # (live responses, n), every one at every step.
        slots, on = np.nonzero(live.T)
        amp_yaw, amp_speed = ev_yaw[on, slots, None], ev_speed[on, slots, None]
        elytra = amp_speed != 0.0
        shape = train_response(
            times[on] - ev_time[on, slots, None],
            p.latency_s,
            np.where(elytra, p.elytra_rise_tau_s, p.rise_tau_s),
            ev_dur[on, slots, None],
            np.where(elytra, p.elytra_decay_tau_s, p.decay_tau_s),
        )
        bounds = np.searchsorted(slots, np.arange(int(slots.max(initial=-1)) + 2))
        for a, b in itertools.pairwise(bounds.tolist()):  # summed oldest first, slot by slot
            induced[on[a:b]] += amp_yaw[a:b] * shape[a:b]
            speed[on[a:b]] += amp_speed[a:b] * shape[a:b]
        speed += p.turn_run_mm_per_deg * np.abs(induced)
        backs = ev_back[on, slots]
        if backs.any():  # a backward walk takes over the forward one as its kernel rises
            backing = np.zeros((m, n))
            np.maximum.at(backing, on[backs], shape[backs])
            speed = (1.0 - backing) * speed - backing * p.backup_speed_mm_s
        self.time_s[rows] = times[last]
        self._steps_done[rows] += steps
        self.session.recover_to(self.trial_start_clock_s[rows] + self.time_s[rows], p, rows)
        return np.where(frozen, 0.0, yaw + induced), np.where(frozen, 0.0, speed)
