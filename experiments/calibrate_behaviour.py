"""``beetle-sim calibrate-behaviour``: the behaviour parameters by simulation-based inference.

The simulator is the replication protocol (19 beetles x 12 trials, the P-controller) on the
reduced backend with the ``prior`` profile and one draw of the calibrated parameters on top;
each draw runs with its own trial seed and population, so the posterior averages over beetles.
Priors are uniform over the literature brackets of ``assets/profiles/prior.json``, or uniform in
their logarithm for the parameters ``--log-prior`` names. The data are
declared in ``assets/calibration_data.json`` (Table S1's moments from the Kp 0.5 navigations,
all nine Table S2 cells, the exclusion counts, Fig. S5A's rise), each with its source; ``--data``
names another such file, which may also declare Fig. 1F's elytra gain in those navigations (a
statistic every bank line holds, ``statistics``).

1. **Bank**: ``--draws`` parameter draws from the prior, each simulated once and its summary
   statistics appended to ``bank.jsonl`` as it finishes (an interrupted bank resumes; a larger
   ``--draws`` extends it).
2. **Posteriors** (``sbi``'s neural posterior estimation, one network per posterior): the final
   posterior on every target, and one leave-one-row-out posterior per t_update row that never
   sees that row's Table S2 cells.
3. **Checks**: posterior predictive simulations for every target, and the held-out rows
   predicted by their leave-one-row-out posteriors (``loro_table_s2.csv``, Table S2's columns).
4. ``calibrated.json``: the final posterior's median, a profile (``--install`` copies it to
   ``assets/profiles/calibrated.json``, which ``--profile calibrated`` reads), and
   ``posterior_samples.csv``, the final posterior's draws (``--install`` copies them to
   ``assets/profiles/calibrated_posterior.csv``, which ``sweep --posterior-draws N`` reads).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
import warnings
from pathlib import Path
from typing import ClassVar

import numpy as np

from beetle_sim import jsonio
from beetle_sim.experiments import responses
from beetle_sim.experiments.analysis import TABLE_S2_COLUMNS, exclusion_counts, table_s2
from beetle_sim.experiments.options import add_seed, add_workers, bounded_int, executor, output_folder
from beetle_sim.experiments.protocol import T_UPDATES, SweepConfig, design
from beetle_sim.experiments.sweep import exclusive
from beetle_sim.model_files import assets_dir
from beetle_sim.profiles import load_profile, posterior_path
from beetle_sim.reference import load_table_s1

CALIBRATED = (
    "yaw_rate_scale",
    "rest_activity",
    "run_tau_s",
    "freeze_rate_per_s",
    "freeze_median_s",
    "freeze_wake_probability",
    "escape_rate_per_s",
    "escape_median_s",
    "antenna_miss_probability",
    "antenna_stop_probability",
    "failure_fatigue",
    "unilateral_half_count",
    "wander_yaw_sd_deg_s",
    "mislabel_fraction",
)
"""The behaviour parameters no single figure pins down (issue 12), with the two older assumptions
the exclusions and Table S1's SDs bound (``results/sensitivity.md``, ``results/profile_wander.md``)
and the capture's share of mislabelled (rather than lost) markers; the prior's other values stay."""
MEASURES = {
    "success": "success_rate_pct",
    "navigation_time": "navigation_time_s",
    "linear_speed": "linear_speed_mm_s",
    "control_effort": "control_effort_stimuli",
    "tracking_error": "tracking_error_mm",
    "distance_to_path": "distance_to_path_mm",
}
"""Table S2's measures as calibration targets, by short name."""
SAW = (
    "Table S1 (the s1 fit, and its moments in the Kp 0.5 navigations)",
    "Fig. 1D (rise)",
    "Fig. 1F (elytra gain)",
    "Table S2 (all nine cells)",
    "exclusion counts (2.5)",
    "Fig. S5A (failure rise)",
)
"""What the calibrated profile saw (``assets/calibration_data.json``)."""


def calibrated_params(free: list[str] | tuple[str, ...] = ()) -> tuple[str, ...]:
    """``CALIBRATED`` and the ``free`` parameters after it (``--free``): each one of the prior
    profile's, with a bracket there, named once."""
    names = (*CALIBRATED, *free)
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"--free must name a parameter not already calibrated, once; got {', '.join(repeated)} again")
    return load_priors(names)[0]


def load_priors(params: tuple[str, ...] = CALIBRATED) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """The calibrated parameters ``params`` and their literature brackets (the priors are uniform
    over them, or uniform in the logarithm for the ``log_prior_params`` a bank names)."""
    path = assets_dir() / "profiles" / "prior.json"
    data = json.loads(path.read_text())["params"]
    unbracketed = [n for n in params if "bracket" not in data.get(n, {})]
    if unbracketed:
        with_bracket = sorted(n for n, entry in data.items() if "bracket" in entry)
        raise ValueError(
            f"calibrated parameter(s) {', '.join(unbracketed)} have no bracket in {str(path)!r}; "
            f"those with one: {', '.join(with_bracket)}"
        )
    low = np.array([data[n]["bracket"][0] for n in params], dtype=float)
    high = np.array([data[n]["bracket"][1] for n in params], dtype=float)
    return tuple(params), low, high


def log_prior_params(params: tuple[str, ...], log: list[str] | tuple[str, ...] = ()) -> tuple[str, ...]:
    """The calibrated parameters whose prior is uniform in the logarithm of their bracket
    (``--log-prior``: for a scale bracketed over an order of magnitude or more, such as a time
    constant, so that its short values are drawn as densely as its long ones), checked: each one
    of ``params``, named once, with a bracket above zero. In ``params``' order."""
    _, low, high = load_priors(params)
    for n in log:
        if n not in params:
            raise ValueError(f"--log-prior {n} is not a calibrated parameter; they are: {', '.join(params)}")
        if list(log).count(n) > 1:
            raise ValueError(f"--log-prior must name a parameter once; got {n} again")
        k = params.index(n)
        if not 0 < low[k] < high[k]:
            raise ValueError(
                f"--log-prior {n}: its bracket is [{low[k]:g}, {high[k]:g}]; a log-uniform prior needs 0 < low < high"
            )
    return tuple(n for n in params if n in log)


DATA_FILE = "calibration_data.json"
"""The declared data of the installed profile, in ``assets/`` (``--data`` names another file)."""
DEFAULT_DATA = f"assets/{DATA_FILE}"
"""How reports name it."""


def load_targets(path: Path | None = None) -> list[dict]:
    """The declared calibration data: name, value, source and (Table S2 cells) t_update_s."""
    path = path or assets_dir() / DATA_FILE
    if not path.is_file():
        raise FileNotFoundError(f"calibration data {str(path)!r} not found")
    try:
        targets = json.loads(path.read_text())["targets"]
        for t in targets:
            t["value"] = float(t["value"])
            if not (isinstance(t["name"], str) and isinstance(t["source"], str) and t["source"]):
                raise ValueError(f"target {t!r} needs a name and a source")
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise ValueError(
            f"{str(path)!r} is not a calibration-data file (targets: name, value, source): {err!r}"
        ) from err
    return targets


def _s1_name(row: dict) -> str:
    """The target name of a Table S1 cell (a row of ``load_table_s1`` or of the navigations' table)."""
    return f"s1/{row['side']}/{row['freq_low_hz']}-{row['freq_high_hz']}"


def statistics(records: list[dict]) -> dict[str, float]:
    """A simulated experiment's values of every statistic a calibration target can name (NaN
    where undefined): the installed data's and Fig. 1F's elytra gain in the analysed Kp 0.5
    navigations, which ``--data`` may declare."""
    out = {}
    for row in table_s2(records):
        for short, column in MEASURES.items():
            out[f"s2/{row['t_update_s']:g}/{row['kp']:g}/{short}"] = float(row[column])
    for row in responses.navigation_table_s1(records):
        out[f"{_s1_name(row)}/mean"] = float(row["mean_deg"])
        out[f"{_s1_name(row)}/sd"] = float(row["sd_deg"])
    counts = exclusion_counts(records)
    out["exclusions/unilateral"] = float(counts["unilateral"])
    out["exclusions/marker_loss"] = float(counts["marker_loss"])
    out["s5a/failure_rise_points"] = float(responses.session_attenuation(records)["failure_rise_points"])
    out["fig1f/elytra_gain_mm_s"] = float(responses.elytra_gain(records)["mean_mm_s"])
    return out


def draw_config(theta: dict, index: int, beetles: int = 19) -> SweepConfig:
    """The simulated experiment of draw ``index``: its own trial seed and population."""
    return SweepConfig(
        beetles=beetles,
        backend="reduced",
        profile="prior",
        seed=index,
        population_seed=index + 1,
        response_overrides={k: float(v) for k, v in theta.items()},
    )


def simulate(config: SweepConfig) -> list[dict]:
    """Every trial of ``config``'s experiment, in memory (one process)."""
    from beetle_sim.experiments.sweep import run_chunk

    specs = design(config)
    work = [([s for s in specs if s.beetle == b], None) for b in range(config.beetles)]
    return list(run_chunk((config, work, 1)))


def simulate_unit(job: tuple[int, dict, int]) -> dict:
    """One executor unit: draw ``index`` simulated, its statistics returned."""
    index, theta, beetles = job
    config = draw_config(theta, index, beetles)
    return {"index": index, "theta": theta, "stats": statistics(simulate(config)), "config_digest": config.digest()}


def prior_draws(seed: int, count: int, params: tuple[str, ...] = CALIBRATED, log: tuple[str, ...] = ()) -> list[dict]:
    """Draws 0..count-1 from the prior of ``params`` (log-uniform for those in ``log``); draw i
    depends on (seed, i) alone, so a bank extends. A log-uniform parameter takes the same
    uniform number a uniform one would, through its bracket's logarithm, so naming one leaves
    every other parameter's draws as they were."""
    names, low, high = load_priors(params)
    is_log = np.array([n in log for n in names], dtype=bool)
    ends = np.log(np.where(is_log, low, 1.0)), np.log(np.where(is_log, high, 1.0))  # a uniform one may start at 0
    out = []
    for i in range(count):
        u = np.random.default_rng([seed, i, 0xCA1B]).random(len(names))
        values = np.where(is_log, np.exp(ends[0] + u * (ends[1] - ends[0])), low + u * (high - low))
        out.append({n: float(v) for n, v in zip(names, values, strict=True)})
    return out


def read_bank(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    rows = []
    lines = path.read_text().splitlines()
    for n, line in enumerate(lines, 1):
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError as err:
            if n == len(lines):  # a line cut by an interrupt: rerun that draw
                break
            raise ValueError(f"{path}:{n} is not a bank line: {err}") from err
    return rows


def bank_log_prior(bank: list[dict]) -> tuple[str, ...]:
    """The parameters a bank drew log-uniformly (each row's ``log_prior``; none in a bank that
    names none, as every bank before ``--log-prior`` existed)."""
    return tuple(bank[0].get("log_prior", ())) if bank else ()


def _with_log_prior(row: dict, log: tuple[str, ...]) -> dict:
    return {**row, "log_prior": list(log)} if log else row


def run_bank(
    out: Path,
    draws: int,
    seed: int,
    beetles: int,
    ex,
    progress=None,
    params: tuple[str, ...] = CALIBRATED,
    log: tuple[str, ...] = (),
) -> list[dict]:
    """Simulate the draws of ``params`` (log-uniform over ``log``) not yet in ``out/bank.jsonl``,
    appending each as it finishes."""
    path = out / "bank.jsonl"
    done = read_bank(path)
    stored = max((r["index"] + 1 for r in done if bank_round(r) == 1), default=0)
    expected = prior_draws(seed, max(draws, stored), params, log)  # those resumed and those to simulate
    for row in done:  # a bank resumes only under the simulator, and over the prior, that began it
        if tuple(row["theta"]) != tuple(params):
            raise ValueError(
                f"{path}: draw {row['index']} calibrates {', '.join(row['theta'])}, not {', '.join(params)} "
                "(another --free): give this bank a new --out"
            )
        if tuple(row.get("log_prior", ())) != tuple(log):
            then = ", ".join(row.get("log_prior", ())) or "none"
            raise ValueError(
                f"{path}: draw {row['index']} was drawn log-uniformly over {then}, not {', '.join(log) or 'none'} "
                "(another --log-prior): give this bank a new --out"
            )
        if bank_round(row) == 1 and row["theta"] != expected[row["index"]]:
            raise ValueError(f"{path}: draw {row['index']} is not prior draw {row['index']} of --seed {seed}")
        if row.get("config_digest") != draw_config(row["theta"], row["index"], beetles).digest():
            raise ValueError(
                f"{path}: draw {row['index']} was simulated under another configuration (another --beetles, "
                "decision clock, beetle-sim version or model files, such as the prior profile's values): "
                "give this bank a new --out"
            )
    path.write_text("".join(jsonio.dumps(r) + "\n" for r in done))  # drop a cut last line
    have = {r["index"] for r in done}
    todo = [(i, theta, beetles) for i, theta in enumerate(expected[:draws]) if i not in have]
    with path.open("a") as f:
        for _, row in ex.stream(simulate_unit, todo) if todo else ():
            row = _with_log_prior(row, log)
            jsonio.append_line(f, row)
            done.append(row)
            if progress:
                progress()
    return sorted(done, key=lambda r: r["index"])


ADOPT_REPLAYS = 3
"""Draws of an adopted bank simulated again before it is taken (``adopt_bank``)."""


def adopt_bank(
    source: Path, out: Path, draws: int, seed: int, beetles: int, ex, params: tuple[str, ...], log: tuple[str, ...] = ()
) -> dict:
    """Take another bank's prior draws into ``out/bank.jsonl`` (``--adopt``): a bank simulated
    under other beetle-sim source (a later commit that changed a report or a docstring) is
    another configuration to ``run_bank``, which would simulate it afresh. It is taken only when
    its draws are this ``--seed``'s prior draws of ``params`` and ``ADOPT_REPLAYS`` of them (the
    first, middle and last taken) simulated again here give the very same statistics; each
    taken row keeps the digest it was simulated under as ``adopted_from``."""
    path = source / "bank.jsonl" if source.is_dir() else source
    if not path.is_file():
        raise ValueError(f"--adopt {source}: no bank.jsonl there")
    if path.resolve() == (out / "bank.jsonl").resolve():
        raise ValueError(f"--adopt {source} is this calibration's own bank")
    rows = [r for r in read_bank(path) if bank_round(r) == 1 and r["index"] < draws]
    if not rows:
        raise ValueError(f"--adopt {path}: no prior draw with index below --draws {draws}")
    expected = prior_draws(seed, draws, params, log)
    for row in rows:
        if tuple(row["theta"]) != tuple(params):
            raise ValueError(
                f"--adopt {path}: draw {row['index']} calibrates {', '.join(row['theta'])}, not {', '.join(params)}"
            )
        if row["theta"] != expected[row["index"]]:
            raise ValueError(
                f"--adopt {path}: draw {row['index']} is not prior draw {row['index']} of --seed {seed}"
                + (f" with --log-prior {', '.join(log)}" if log else "")
            )
    have = {r["index"] for r in read_bank(out / "bank.jsonl")}
    new = sorted((r for r in rows if r["index"] not in have), key=lambda r: r["index"])
    if not new:
        return {"source": str(path), "rows": 0, "replayed": []}
    picks = sorted({new[0]["index"], new[len(new) // 2]["index"], new[-1]["index"]})[:ADOPT_REPLAYS]
    by_index = {r["index"]: r for r in new}
    jobs = [(i, by_index[i]["theta"], beetles) for i in picks]
    for _, fresh in ex.stream(simulate_unit, jobs):
        old = json.loads(jsonio.dumps(by_index[fresh["index"]]["stats"]))
        now = json.loads(jsonio.dumps(fresh["stats"]))
        # a statistic added since (one the older bank's lines do not hold) is no other simulator
        differ = sorted(k for k in old if old[k] != now.get(k))
        if differ:
            k = differ[0]
            raise ValueError(
                f"--adopt {path}: draw {fresh['index']} simulated here gives {k} = {now.get(k)}, the bank "
                f"{old.get(k)} ({len(differ)} statistics differ): that bank's simulator is not this one"
            )
    with (out / "bank.jsonl").open("a") as f:
        for row in new:
            digest = draw_config(row["theta"], row["index"], beetles).digest()
            taken = {k: v for k, v in row.items() if k != "log_prior"}
            jsonio.append_line(
                f, _with_log_prior({**taken, "config_digest": digest, "adopted_from": row["config_digest"]}, log)
            )
    return {"source": str(path), "rows": len(new), "replayed": picks}


def bank_params(bank: list[dict]) -> tuple[str, ...]:
    """The parameters a bank calibrates (each row's draw names them, in order)."""
    return tuple(bank[0]["theta"])


def bank_matrices(bank: list[dict], names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The bank's draws and its statistics ``names``; a name some line does not hold (a target
    of declared data the bank was not simulated for, or a misspelt one) is refused."""
    for r in bank:
        missing = [n for n in names if n not in r["stats"]]
        if missing:
            raise ValueError(
                f"bank draw {r['index']} holds no statistic {missing[0]!r} (a target of the declared data): "
                f"a bank simulated before that statistic existed needs a new --out; a line holds "
                f"{', '.join(sorted(r['stats']))}"
            )
    theta = np.array([[r["theta"][n] for n in bank_params(bank)] for r in bank], dtype=float)
    x = np.array([[r["stats"][n] for n in names] for r in bank], dtype=float)  # null (undefined): NaN
    # A cell with no successful trial has no navigation time: the bank's mean stands in for it.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a column undefined in every draw: 0
        fill = np.nan_to_num(np.nanmean(x, axis=0))
    return theta, np.where(np.isfinite(x), x, fill)


class _NoTracking:
    """sbi's training tracker that keeps nothing (its default writes TensorBoard logs into the
    working directory's ``sbi-logs/``); the training's outcome is in the report."""

    log_dir = None

    def log_metric(self, name, value, step=None) -> None:
        pass

    def log_metrics(self, metrics, step=None) -> None:
        pass

    def log_params(self, params) -> None:
        pass

    def add_figure(self, name, figure, step=None) -> None:
        pass

    def flush(self) -> None:
        pass


def sbi_prior(low: np.ndarray, high: np.ndarray, is_log: np.ndarray):
    """The prior over the brackets [low, high) as ``sbi`` takes it: sbi's ``BoxUniform`` when
    every parameter's is uniform, otherwise each parameter's own one-dimensional prior
    (``MultipleIndependent``), a log-uniform one (``is_log``) uniform over its bracket's logarithm."""
    import torch
    from sbi.utils import BoxUniform, MultipleIndependent
    from torch.distributions import Distribution, Uniform, constraints

    low32, high32 = torch.tensor(low, dtype=torch.float32), torch.tensor(high, dtype=torch.float32)
    if not np.any(is_log):
        return BoxUniform(low32, high32)

    class LogUniform(Distribution):
        """Uniform in the logarithm over [low, high), its density and support in the parameter's
        own units (so a draw kept just under ``high`` in float32 stays inside)."""

        arg_constraints: ClassVar[dict] = {}  # no parameter checks: the bracket is checked on loading

        def __init__(self, lo, hi):
            self.low, self.high, self.width = lo, hi, hi.log() - lo.log()
            super().__init__(batch_shape=lo.shape, validate_args=False)

        @constraints.dependent_property
        def support(self):
            return constraints.interval(self.low, self.high)

        @property
        def mean(self):
            return (self.high - self.low) / self.width

        @property
        def variance(self):
            return (self.high**2 - self.low**2) / (2 * self.width) - self.mean**2

        def sample(self, sample_shape=()):
            u = torch.rand(self._extended_shape(torch.Size(sample_shape)))
            return torch.exp(self.low.log() + u * self.width)

        def log_prob(self, value):
            inside = (value >= self.low) & (value < self.high)
            return torch.where(inside, -value.log() - self.width.log(), -math.inf)

    dists = [
        LogUniform(lo.reshape(1), hi.reshape(1)) if log else Uniform(lo.reshape(1), hi.reshape(1), validate_args=False)
        for lo, hi, log in zip(low32, high32, is_log, strict=True)
    ]
    return MultipleIndependent(dists, validate_args=False)


def bank_round(row: dict) -> int:
    """The round a bank row was drawn in: 1, the prior; r >= 2, the posterior of rounds < r."""
    return int(row.get("round", 1))


def train_posterior(
    bank: list[dict], targets: list[dict], seed: int, max_epochs: int | None = None, proposals: dict | None = None
):
    """NPE trained on the bank for ``targets``: the posterior, the paper's values as its
    condition, and the prior's box (low, high). Training stops when the validation loss has not
    improved for 20 epochs (sbi's rule), or after ``max_epochs``.

    Rows of a later round (``bank_round`` r >= 2) were drawn from the posterior ``proposals[r]``,
    not the prior: with any of them the network is trained by sbi's atomic loss (APT, NPE-C),
    which corrects for the proposal whatever it was, plus maximum likelihood on the prior rows
    (``use_combined_loss``: it keeps the density from leaking out of the bounded prior)."""
    import torch
    from sbi.inference import NPE

    names = [t["name"] for t in targets]
    theta, x = bank_matrices(bank, names)
    rounds = np.array([bank_round(r) for r in bank])
    _, low, high = load_priors(bank_params(bank))
    torch.manual_seed(seed)
    low32, high32 = torch.tensor(low, dtype=torch.float32), torch.tensor(high, dtype=torch.float32)
    prior = sbi_prior(low, high, np.isin(bank_params(bank), bank_log_prior(bank)))
    # The prior's density is zero at its upper bound (torch's Uniform): a draw that rounds onto
    # it in float32 would give the atomic loss an infinite term, so it is kept just inside.
    # Likewise at the lower bound, where float32 may round a draw (a log-uniform one: exp of a log) to just below it.
    theta32 = torch.tensor(theta, dtype=torch.float32).clamp(
        torch.nextafter(low32, high32), torch.nextafter(high32, low32)
    )
    inference = NPE(prior=prior, show_progress_bars=False, tracker=_NoTracking())
    for r in sorted(set(rounds.tolist())):  # the prior's rows first: sbi counts rounds as they come
        rows = torch.from_numpy(rounds == r)
        proposal = None if r == 1 else (proposals or {}).get(r)
        if r > 1 and proposal is None:
            raise ValueError(f"round {r}'s bank rows need the posterior they were drawn from")
        inference.append_simulations(theta32[rows], torch.tensor(x, dtype=torch.float32)[rows], proposal)
    estimator = inference.train(
        training_batch_size=min(100, len(bank)),
        show_train_summary=False,
        max_num_epochs=max_epochs or 2**31 - 1,
        use_combined_loss=bool((rounds > 1).any()),
    )
    observed = torch.tensor([[t["value"] for t in targets]], dtype=torch.float32)
    # the paper's values as the default condition: sbi asks it of a later round's proposal
    return inference.build_posterior(estimator).set_default_x(observed), observed, low, high


SAMPLE_BATCHES = 50
"""``sample_in_prior`` draws at most this many batches of 4 x the samples asked for."""


def sample_in_prior(posterior, observed, low: np.ndarray, high: np.ndarray, samples: int) -> tuple[np.ndarray, float]:
    """``samples`` draws of ``posterior`` at ``observed`` inside the prior's box, and the
    fraction of the network's draws that fell outside it (its leakage). Drawn from the network
    directly, the draws outside dropped, in batches of 4 x ``samples`` until enough fall inside
    (at most ``SAMPLE_BATCHES``): rejection inside sbi can stall when the paper's values lie
    where the simulator rarely goes. A large leakage says the model misses the data; if fewer
    than 10 draws of the first batch fall inside, its first ``samples`` are clipped to the box."""
    kept, drawn_count = [], 0
    for _ in range(SAMPLE_BATCHES):
        with warnings.catch_warnings():  # sbi warns of the draws outside the prior: the leakage, reported
            warnings.filterwarnings("ignore", message=".*lie outside the prior support")
            drawn = posterior.sample((4 * samples,), x=observed, show_progress_bars=False, reject_outside_prior=False)
        drawn = drawn.detach().numpy().astype(float)
        drawn_count += len(drawn)
        kept.append(drawn[np.all((drawn >= low) & (drawn < high), axis=1)])  # the prior's support
        inside_count = sum(map(len, kept))
        if inside_count >= samples or inside_count < 10:  # enough, or hopeless: clipped below
            break
    inside = np.concatenate(kept)
    leakage = float(1.0 - len(inside) / drawn_count)
    if len(inside) < 10:
        return np.clip(drawn[:samples], low, np.nextafter(high, low)), leakage
    return inside[:samples], leakage


def fit_posterior(
    bank: list[dict],
    targets: list[dict],
    seed: int,
    samples: int = 2000,
    max_epochs: int | None = None,
    proposals: dict | None = None,
    networks: int = 1,
) -> tuple[np.ndarray, float]:
    """Posterior samples at the paper's values (samples, params) from ``train_posterior``, and
    the posterior's leakage (``sample_in_prior``). With ``networks`` > 1, that many networks,
    trained from seeds ``seed``, ``seed + 1``, ..., each give their share of the samples, pooled
    (an ensemble: the median of a broad posterior then hangs less on one network's training,
    ``docs/measured.md``); the leakage is their mean. One network is the posterior as before."""
    parts, leakages = [], []
    for k in range(networks):
        posterior, observed, low, high = train_posterior(bank, targets, seed + k, max_epochs, proposals)
        share = samples // networks + (1 if k < samples % networks else 0)
        drawn, leakage = sample_in_prior(posterior, observed, low, high, share)
        parts.append(drawn)
        leakages.append(leakage)
    return np.concatenate(parts), float(np.mean(leakages))


ROUND_INDEX = 1_000_000
"""Draw k of round r >= 2 is bank draw ``r * ROUND_INDEX + k`` (its own trial seed and
population, never a prior draw's: ``--draws`` is at most 100,000)."""
MAX_ROUNDS = 5
"""``--rounds`` at most (round r's indices stay below the predictive draws' 10,000,000)."""


def run_round(
    out: Path,
    r: int,
    bank: list[dict],
    targets: list[dict],
    count: int,
    seed: int,
    beetles: int,
    ex,
    max_epochs: int | None = None,
    proposals: dict | None = None,
    progress=None,
):
    """Round ``r`` of sequential NPE: the posterior of the bank's rounds before ``r`` (the
    proposal), ``count`` draws of it inside the prior, and their simulations appended to
    ``out/bank.jsonl`` as each finishes. The draws are written to ``out/round{r}.json`` before
    any is simulated, so an interrupted round resumes on the very same draws. Returns the
    round's rows and its proposal."""
    import torch

    params = bank_params(bank)
    earlier = [row for row in bank if bank_round(row) < r]
    proposal, observed, low, high = train_posterior(earlier, targets, seed + r, max_epochs, proposals)
    path = out / f"round{r}.json"
    if path.is_file():
        saved = json.loads(path.read_text())
        if saved["params"] != list(params) or saved["seed"] != seed or len(saved["draws"]) != count:
            raise ValueError(
                f"{path} holds {len(saved['draws'])} draws of {', '.join(saved['params'])} at --seed "
                f"{saved['seed']}, not --round-draws {count} of {', '.join(params)} at --seed {seed}: give "
                "this calibration a new --out"
            )
        draws = saved["draws"]
    else:
        torch.manual_seed(seed * 1000 + r)
        samples, leakage = sample_in_prior(proposal, observed, low, high, count)
        draws = [dict(zip(params, map(float, v), strict=True)) for v in samples]
        record = {"round": r, "seed": seed, "params": list(params), "earlier_rows": len(earlier)}
        partial = path.with_suffix(".json.part")  # written whole, then renamed: a cut write leaves no half file
        partial.write_text(json.dumps({**record, "proposal_leakage": leakage, "draws": draws}) + "\n")
        partial.replace(path)
    indices = [r * ROUND_INDEX + k for k in range(count)]
    have = {row["index"]: row for row in bank if bank_round(row) == r}
    for row in have.values():
        if row["index"] not in indices or row["theta"] != draws[indices.index(row["index"])]:
            raise ValueError(f"{out / 'bank.jsonl'}: draw {row['index']} is not a draw of {path}")
    todo = [(i, theta, beetles) for i, theta in zip(indices, draws, strict=True) if i not in have]
    rows = list(have.values())
    with (out / "bank.jsonl").open("a") as f:
        for _, row in ex.stream(simulate_unit, todo) if todo else ():
            row = _with_log_prior({**row, "round": r}, bank_log_prior(bank))
            jsonio.append_line(f, row)
            rows.append(row)
            if progress:
                progress()
    return sorted(rows, key=lambda row: row["index"]), proposal


def write_posterior(samples: np.ndarray, path: Path, params: tuple[str, ...]) -> None:
    """The final posterior's draws as CSV, one column per calibrated parameter (what ``sweep
    --posterior-draws`` reads back, ``profiles.posterior_draws``)."""
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(params)
        writer.writerows([repr(float(v)) for v in row] for row in samples)


def read_posterior(path: Path) -> tuple[tuple[str, ...], np.ndarray]:
    """``write_posterior``'s file back: the parameters and the draws (draws, params)."""
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    return tuple(rows[0]), np.array(rows[1:], dtype=float)


def point(samples: np.ndarray, params: tuple[str, ...]) -> dict:
    """The posterior's point estimate: each parameter's median."""
    return {n: float(v) for n, v in zip(params, np.median(samples, axis=0), strict=True)}


def predictive(ex, samples: np.ndarray, params: tuple[str, ...], draws: int, seed: int, beetles: int) -> list[dict]:
    """Simulations at ``draws`` posterior samples (the first of a seeded shuffle), new seeds."""
    pick = np.random.default_rng([seed, 0x99C]).permutation(len(samples))[:draws]
    jobs = [
        (10_000_000 + k, dict(zip(params, map(float, samples[j]), strict=True)), beetles) for k, j in enumerate(pick)
    ]
    return [row for _, row in ex.stream(simulate_unit, jobs)]


def _pairs_figure(samples: np.ndarray, params: tuple[str, ...], out: Path, log_prior: tuple[str, ...] = ()) -> Path:
    """A corner plot of the final posterior: each marginal on the diagonal, each pair below it,
    every axis over its prior bracket; tick labels on the outer row and column only."""
    from matplotlib.ticker import MaxNLocator

    from beetle_sim.experiments.plotting import pyplot, save

    plt = pyplot()
    _, low, high = load_priors(params)
    log = [p in log_prior for p in params]
    n = len(params)
    shown = samples[:500]  # enough to show each pair's shape, in a file of a few hundred kB
    fig = plt.figure(figsize=(1.3 * n, 1.3 * n))
    grid = fig.add_gridspec(n, n, left=0.07, right=0.99, bottom=0.08, top=0.96, wspace=0.08, hspace=0.08)
    for i in range(n):
        for j in range(i + 1):
            ax = fig.add_subplot(grid[i, j])
            if i == j:
                bins = np.geomspace(low[i], high[i], 31) if log[i] else np.linspace(low[i], high[i], 31)
                ax.hist(samples[:, i], bins=bins, color="C0")
                ax.set_yticks([])
            else:
                ax.plot(shown[:, j], shown[:, i], ".", ms=1, alpha=0.3)
                if log[i]:
                    ax.set_yscale("log")
                else:
                    ax.yaxis.set_major_locator(MaxNLocator(3, prune="both"))
                ax.set_ylim(low[i], high[i])
            if log[j]:  # a log-uniform prior's axis in its logarithm, where that prior is flat
                ax.set_xscale("log")
            else:
                ax.xaxis.set_major_locator(MaxNLocator(3, prune="both"))
            ax.set_xlim(low[j], high[j])
            ax.tick_params(labelsize=6, labelbottom=i == n - 1, labelleft=j == 0 and i > 0)
            if i == n - 1:
                ax.set_xlabel(params[j], fontsize=7, rotation=20, ha="right")
            if j == 0 and i > 0:
                ax.set_ylabel(params[i], fontsize=7)
    fig.suptitle("Final posterior: marginals (diagonal) and pairs, over the prior brackets")
    # The grid's margins are set above: no layout pass over its n (n + 1) / 2 axes.
    return save(fig, out / "posterior_pairs.png", dpi=70, layout=False)


def loro_rows(targets, bank, ex, seed, beetles, predict_draws, max_epochs=None, networks=1) -> tuple[list[dict], dict]:
    """Each t_update row predicted by the posterior that did not see it (Table S2's columns)."""
    rows, posteriors, params = [], {}, bank_params(bank)
    for t_update in T_UPDATES:
        seen = [t for t in targets if t.get("t_update_s") != t_update]
        samples, leakage = fit_posterior(bank, seen, seed, max_epochs=max_epochs, networks=networks)
        posteriors[str(t_update)] = {**point(samples, params), "leakage": leakage}
        sims = predictive(ex, samples, params, predict_draws, seed + int(10 * t_update), beetles)
        for kp in (0.25, 0.5, 0.75):
            row = {"t_update_s": t_update, "kp": kp}
            for short, column in MEASURES.items():
                values = [s["stats"][f"s2/{t_update:g}/{kp:g}/{short}"] for s in sims]
                row[column] = float(np.nanmean(values)) if np.isfinite(values).any() else math.nan
            rows.append(row)
    return rows, posteriors


LORO_SUCCESS_N = 17
"""Done-when 2 of issue 12: a held-out cell's success counts when it is inside the Wilson 95 %
interval of the paper's rate at n = 17 (the paper's 14-20 analysed trials per pair)."""
LORO_TOLERANCE = 0.30
"""... and its navigation time and linear speed when within ±30 % of the paper's."""


def loro_scores(rows: list[dict]) -> dict:
    """How many held-out cells the leave-one-row-out predictions get right (Done-when 2)."""
    from scipy import stats

    from beetle_sim.experiments.analysis import load_paper_table_s2

    paper = {(r["t_update_s"], r["kp"]): r for r in load_paper_table_s2()}
    success = time_ = speed = 0
    for r in rows:
        p = paper[(r["t_update_s"], r["kp"])]
        wins = round(p["success_rate_pct"] / 100.0 * LORO_SUCCESS_N)
        ci = stats.binomtest(wins, LORO_SUCCESS_N).proportion_ci(0.95, method="wilson")
        success += bool(100 * ci.low <= r["success_rate_pct"] <= 100 * ci.high)
        time_ += bool(abs(r["navigation_time_s"] / p["navigation_time_s"] - 1.0) <= LORO_TOLERANCE)
        speed += bool(abs(r["linear_speed_mm_s"] / p["linear_speed_mm_s"] - 1.0) <= LORO_TOLERANCE)
    return {
        "success_in_wilson_95": success,
        "navigation_time_within_30pct": time_,
        "linear_speed_within_30pct": speed,
        "cells": len(rows),
    }


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "calibrate-behaviour", parents=[common], help="calibrate the behaviour parameters by simulation-based inference"
    )
    p.add_argument("--draws", type=bounded_int(10, 100_000), default=600, help="prior draws in the bank")
    p.add_argument("--beetles", type=bounded_int(1, 1000), default=19, help="beetles per simulated experiment")
    p.add_argument(
        "--predictive", type=bounded_int(1, 1000), default=8, help="posterior predictive simulations per posterior"
    )
    p.add_argument(
        "--max-epochs",
        type=bounded_int(1, 1_000_000),
        default=None,
        help="cap each posterior network's training (default: until its validation loss stops improving)",
    )
    p.add_argument(
        "--networks",
        type=bounded_int(1, 20),
        default=1,
        help="networks per posterior, trained from --seed, --seed + 1, ..., their draws pooled (default 1)",
    )
    p.add_argument(
        "--data",
        type=Path,
        default=None,
        metavar="FILE",
        help="the declared calibration data, a file of calibration_data.json's form "
        f"(default: {DEFAULT_DATA}, the installed profile's)",
    )
    p.add_argument(
        "--install",
        action="store_true",
        help="also write assets/profiles/calibrated.json and calibrated_posterior.csv (its draws)",
    )
    p.add_argument(
        "--free",
        action="append",
        default=[],
        metavar="PARAM",
        help="also calibrate this prior-profile parameter over its bracket in assets/profiles/prior.json "
        f"(repeat for several; always calibrated: {', '.join(CALIBRATED)})",
    )
    p.add_argument(
        "--log-prior",
        action="append",
        default=[],
        metavar="PARAM",
        help="draw this calibrated parameter uniformly in the logarithm of its bracket instead of uniformly "
        "(repeat for several; for a scale bracketed over an order of magnitude or more, such as run_tau_s)",
    )
    p.add_argument(
        "--rounds",
        type=bounded_int(1, MAX_ROUNDS),
        default=1,
        help="rounds of sequential NPE: after the prior bank, each round simulates --round-draws draws of "
        "the posterior of the rounds before (default 1: the prior bank alone)",
    )
    p.add_argument("--round-draws", type=bounded_int(10, 100_000), default=200, help="draws per round after the first")
    p.add_argument(
        "--adopt",
        type=Path,
        default=None,
        metavar="BANK",
        help="first take the prior draws of another bank (its folder or bank.jsonl), simulated under other "
        f"beetle-sim source, once {ADOPT_REPLAYS} of them simulated again here match it exactly",
    )
    add_seed(p, help="prior draws, network training and predictive simulations")
    add_workers(p)
    p.add_argument("--out", type=output_folder, default=Path("out/calibration"), help="output folder")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> dict:
    from tqdm import tqdm

    if args.install and args.data is not None:
        raise ValueError(f"--install writes the profile {DEFAULT_DATA} declares: drop --data")
    targets = load_targets(args.data)
    params = calibrated_params(args.free)
    log = log_prior_params(params, args.log_prior)
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    phases = {}  # this run's seconds in each step (a resumed run times only what it did)

    def lap(name: str) -> None:
        phases[name] = time.perf_counter() - started - sum(phases.values())

    with exclusive(args.out, "calibration"), executor(args) as ex:
        adopted = None
        if args.adopt is not None:
            adopted = adopt_bank(args.adopt, args.out, args.draws, args.seed, args.beetles, ex, params, log)
            lap("adoption")
        have = len([r for r in read_bank(args.out / "bank.jsonl") if bank_round(r) == 1 and r["index"] < args.draws])
        with tqdm(total=args.draws, initial=have, desc="bank", unit="draw", disable=None) as bar:
            stored = run_bank(args.out, args.draws, args.seed, args.beetles, ex, bar.update, params, log)
        bank = [r for r in stored if bank_round(r) == 1 and r["index"] < args.draws]
        lap("prior bank")
        rows, proposals = list(bank), {}
        for r in range(2, args.rounds + 1):
            before = [row for row in stored if bank_round(row) == r]
            with tqdm(total=args.round_draws, initial=len(before), desc=f"round {r}", unit="draw", disable=None) as bar:
                drawn, proposals[r] = run_round(
                    args.out,
                    r,
                    rows + before,
                    targets,
                    args.round_draws,
                    args.seed,
                    args.beetles,
                    ex,
                    args.max_epochs,
                    proposals,
                    bar.update,
                )
            rows += drawn
            lap(f"round {r}")
        samples, leakage = fit_posterior(
            rows, targets, args.seed, max_epochs=args.max_epochs, proposals=proposals, networks=args.networks
        )
        estimate = point(samples, params)
        checks = predictive(ex, samples, params, args.predictive, args.seed, args.beetles)
        lap("final posterior and its checks")
        loro, loro_points = loro_rows(
            targets,
            bank,
            ex,
            args.seed,
            args.beetles,
            args.predictive,
            max_epochs=args.max_epochs,
            networks=args.networks,
        )
        lap("held-out posteriors")
    write_posterior(samples, args.out / "posterior_samples.csv", params)
    figure = _pairs_figure(samples, params, args.out, log)
    with (args.out / "loro_table_s2.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=TABLE_S2_COLUMNS, extrasaction="ignore", restval="")
        writer.writeheader()
        writer.writerows(loro)
    ppc = []
    for t in targets:
        values = np.array([c["stats"].get(t["name"], math.nan) for c in checks], dtype=float)
        finite = values[np.isfinite(values)]
        ppc.append(
            {
                "name": t["name"],
                "paper": t["value"],
                "mean": float(finite.mean()) if len(finite) else math.nan,
                "low": float(np.percentile(finite, 5)) if len(finite) else math.nan,
                "high": float(np.percentile(finite, 95)) if len(finite) else math.nan,
            }
        )
    prior = json.loads((assets_dir() / "profiles" / "prior.json").read_text())
    profile = {
        "profile": "calibrated",
        "description": "The final posterior's median of the behaviour parameters (beetle-sim calibrate-behaviour), "
        "on top of the prior profile's other values and its fit.",
        "fit": load_profile("prior").fit,
        "saw": list(SAW),
        "bank": {
            "draws": len(bank),
            "rounds": args.rounds,
            "round_draws": args.round_draws if args.rounds > 1 else 0,
            "seed": args.seed,
            "beetles": args.beetles,
            "calibrated": list(params),
            "log_prior": list(log),
            "networks": args.networks,
            **({"data": str(args.data)} if args.data is not None else {}),
        },
        "params": {
            **prior["params"],
            **{n: {"value": v, "source": "final posterior median (calibrate-behaviour)"} for n, v in estimate.items()},
        },
    }
    (args.out / "calibrated.json").write_text(json.dumps(profile, indent=1) + "\n")
    if args.install:
        (assets_dir() / "profiles" / "calibrated.json").write_text(json.dumps(profile, indent=1) + "\n")
        write_posterior(samples, posterior_path("calibrated"), params)
    result = {
        "reachability": reachability(bank, targets),
        "bank_draws": len(bank),
        "rounds": args.rounds,
        "round_draws": args.round_draws if args.rounds > 1 else 0,
        "adopted": adopted,
        "log_prior": list(log),
        "networks": args.networks,
        "data": DEFAULT_DATA if args.data is None else str(args.data),
        "phase_wall_s": phases,
        "wall_s": time.perf_counter() - started,
        "posterior_median": estimate,
        "posterior_leakage": leakage,
        "loro_posterior_medians": loro_points,
        "loro_table_s2": loro,
        "posterior_predictive": ppc,
        "figure": str(figure),
    }
    (args.out / "summary.json").write_text(jsonio.dumps(result, indent=1) + "\n")
    (args.out / "report.md").write_text(report_md(result, targets))
    print(
        f"bank of {len(bank)} prior draws ({phases['prior bank']:.0f} s this run); posterior median: "
        + ", ".join(f"{k} {v:.3g}" for k, v in estimate.items())
    )
    print(f"wrote {args.out}/calibrated.json, loro_table_s2.csv, report.md, posterior_pairs.png")
    return result


UNILATERAL_BAND = (15.0, 45.0)
"""Issue 12's band for the unilateral exclusions (the paper's 30 of 228, 2.5)."""
SUCCESS_CI_LOW_PCT, SUCCESS_CI_HIGH_PCT = 63.8, 77.8
"""The paper's 95 % interval for its success over analysed trials (71 %, 2.5)."""


def mean_of(stats: dict, suffix: str) -> float:
    """Mean size of the finite statistics named ``*suffix`` (sizes: the left turns are negative)."""
    values = [abs(v) for k, v in stats.items() if k.endswith(suffix) and v is not None and math.isfinite(v)]
    return float(np.mean(values)) if values else math.nan


def table_s1_bins(stats: dict, cells: list[dict]) -> int:
    """Bins of one draw's Table S1 in the navigations (``cells``: the paper's) that match the
    paper's, by the rule every sweep report uses (``responses.table_s1_match``); a bin the draw
    has no turns in does not."""
    rows = []
    for cell in cells:
        mean, sd = stats.get(f"{_s1_name(cell)}/mean"), stats.get(f"{_s1_name(cell)}/sd")
        if mean is not None and sd is not None:
            rows.append({**cell, "mean_deg": mean, "sd_deg": sd})
    return responses.table_s1_match(rows)["bins_matched"] if rows else 0


def reachability(bank: list[dict], targets: list[dict]) -> dict:
    """Whether the bank's simulator reaches the data's combination at all: the draws whose
    unilateral exclusions fall in the band, how many of those also succeed no more than the
    paper's interval allows (mean over the nine cells), how many succeed that little while
    turning at least 90 % of the paper's top-bin turn (Table S1 in the navigations, 33-40 Hz,
    both antennae), and how those two move together across the draws; and how many draws meet
    Table S1 in the navigations in 6 or more, and in all 8, of its bins."""
    paper = {t["name"]: t["value"] for t in targets}
    paper_success, paper_top = mean_of(paper, "/success"), mean_of(paper, "/33-40/mean")
    success = np.array([mean_of(r["stats"], "/success") for r in bank])
    top = np.array([mean_of(r["stats"], "/33-40/mean") for r in bank])
    excluded = np.array([r["stats"].get("exclusions/unilateral", math.nan) for r in bank], dtype=float)
    in_band = (excluded >= UNILATERAL_BAND[0]) & (excluded <= UNILATERAL_BAND[1])
    low_success = success <= SUCCESS_CI_HIGH_PCT
    both = np.isfinite(success) & np.isfinite(top)
    r = float(np.corrcoef(success[both], top[both])[0, 1]) if both.sum() > 2 else math.nan
    cells = load_table_s1()
    table_s1 = np.array([table_s1_bins(row["stats"], cells) for row in bank], dtype=int)
    return {
        "draws": len(bank),
        "unilateral_in_band": int(in_band.sum()),
        "and_success_at_most_ci_high": int((in_band & low_success).sum()),
        "draws_with_paper_top_bin_and_success": int((low_success & (top >= 0.9 * paper_top)).sum()),
        "success_top_bin_correlation": r,
        "table_s1_at_least_6_bins": int((table_s1 >= 6).sum()),
        "table_s1_all_8_bins": int((table_s1 == 8).sum()),
        "table_s1_most_bins": int(table_s1.max(initial=0)),
        "paper_success_pct": paper_success,
        "paper_top_bin_deg": paper_top,
    }


def _rounds_lines(result: dict) -> list[str]:
    lines = []
    adopted = result.get("adopted")
    if adopted and adopted["rows"]:
        replayed = ", ".join(map(str, adopted["replayed"]))
        lines.append(
            f"{adopted['rows']} of the prior draws were adopted from `{adopted['source']}` (simulated under other "
            f"source) after draws {replayed} simulated again here gave the same statistics exactly."
        )
    if result.get("rounds", 1) > 1:
        lines.append(
            f"Then {result['rounds'] - 1} round(s) of sequential NPE, {result['round_draws']} draws each from the "
            "posterior of the rounds before (sbi's atomic loss, with maximum likelihood on the prior draws). "
            "The final posterior is trained on every round; each leave-one-row-out posterior on the prior draws "
            "alone, so no held-out row chose where the simulator ran."
        )
    return [*lines, ""] if lines else []


def report_md(result: dict, targets: list[dict]) -> str:
    from beetle_sim.experiments.analysis import load_paper_table_s2

    paper = {(r["t_update_s"], r["kp"]): r for r in load_paper_table_s2()}
    lines = [
        "# Behaviour calibration (simulation-based inference)",
        "",
        f"Bank: {result['bank_draws']} prior draws, each the replication protocol on the reduced backend. "
        f"Data: `{result.get('data', DEFAULT_DATA)}` ({len(targets)} targets). "
        "Priors uniform over the brackets of `assets/profiles/prior.json`"
        + (
            f", log-uniform for {', '.join(f'`{n}`' for n in result['log_prior'])} (`--log-prior`)."
            if result.get("log_prior")
            else "."
        )
        + (
            f" Each posterior pools the draws of {result['networks']} networks (`--networks`)."
            if result.get("networks", 1) > 1
            else ""
        ),
        "",
        "This run's time (a resumed run counts only what it did): "
        + ", ".join(f"{name} {seconds:.0f} s" for name, seconds in result["phase_wall_s"].items())
        + f"; total {result['wall_s']:.0f} s.",
        "",
        *_rounds_lines(result),
        "## Final posterior (median)",
        "",
        "| parameter | median | held out t_update 1.0 / 1.5 / 2.0 |",
        "|---|---|---|",
    ]
    for n, v in result["posterior_median"].items():
        loro = " / ".join(f"{p[n]:.3g}" for p in result["loro_posterior_medians"].values())
        lines.append(f"| `{n}` | {v:.3g} | {loro} |")
    leak = " / ".join(f"{100 * p['leakage']:.0f} %" for p in result["loro_posterior_medians"].values())
    lines.append(f"| network draws outside the prior (leakage) | {100 * result['posterior_leakage']:.0f} % | {leak} |")
    lines += [
        "",
        "![pairs](posterior_pairs.png)",
        "",
        "## Leave-one-row-out predictions of Table S2 (each row by the posterior that never saw it)",
        "",
        "| t_update | Kp | success % (paper) | navigation time s (paper) | linear speed mm/s (paper) |",
        "|---|---|---|---|---|",
    ]
    score = loro_scores(result["loro_table_s2"])
    for r in result["loro_table_s2"]:
        p = paper[(r["t_update_s"], r["kp"])]
        lines.append(
            f"| {r['t_update_s']} | {r['kp']} | {r['success_rate_pct']:.0f} ({p['success_rate_pct']:.0f}) | "
            f"{r['navigation_time_s']:.0f} ({p['navigation_time_s']:.0f}) | "
            f"{r['linear_speed_mm_s']:.1f} ({p['linear_speed_mm_s']:.1f}) |"
        )
    lines += [
        "",
        f"Held-out cells whose success is inside the Wilson 95 % interval of the paper's at n = {LORO_SUCCESS_N}: "
        f"**{score['success_in_wilson_95']}/{score['cells']}**; navigation time within ±30 %: "
        f"**{score['navigation_time_within_30pct']}/{score['cells']}**; linear speed within ±30 %: "
        f"**{score['linear_speed_within_30pct']}/{score['cells']}**. The predictions are the means of "
        "posterior predictive simulations on the reduced backend.",
        "",
        "## Posterior predictive checks (every target)",
        "",
        "| target | paper | predictive mean | 90 % interval |",
        "|---|---|---|---|",
    ]
    for c in result["posterior_predictive"]:
        lines.append(f"| {c['name']} | {c['paper']:.3g} | {c['mean']:.3g} | {c['low']:.3g}-{c['high']:.3g} |")
    if "reachability" in result:
        r = result["reachability"]
        low, high = UNILATERAL_BAND
        lines += [
            "",
            "## Can the simulator reach the data? (the bank's draws)",
            "",
            f"- unilateral exclusions in {low:.0f}-{high:.0f} (paper 30): **{r['unilateral_in_band']}** of "
            f"{r['draws']} draws; of those, mean cell success at most {SUCCESS_CI_HIGH_PCT} % (the paper's "
            f"{r['paper_success_pct']:.0f} %): **{r['and_success_at_most_ci_high']}**",
            f"- draws with that success and a top-bin turn (33-40 Hz, both antennae) of at least 90 % of the "
            f"paper's {r['paper_top_bin_deg']:.1f}°: **{r['draws_with_paper_top_bin_and_success']}**",
            f"- correlation across the draws between mean cell success and the top-bin turn: "
            f"**{r['success_top_bin_correlation']:.2f}** (near 1: across the prior, a draw succeeds less only by "
            "turning less)",
            f"- Table S1 in the navigations (a bin's mean within ±{responses.MEAN_TOLERANCE_DEG}° and its SD "
            f"within ±{100 * responses.SD_TOLERANCE:.0f} % of the paper's): 6 or more of 8 bins in "
            f"**{r['table_s1_at_least_6_bins']}** draws, all 8 in **{r['table_s1_all_8_bins']}** (the most: "
            f"{r['table_s1_most_bins']})",
        ]
    return "\n".join(lines) + "\n"
