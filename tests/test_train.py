"""Training with stable-baselines3, policy files, evaluation through the protocol and comparison."""

import json
import zipfile

import numpy as np
import pytest

from beetle_sim.controllers.policy import META_ENTRY, PolicyController, inspect_archive, load_policy
from beetle_sim.envs.session import ProtocolEnv
from beetle_sim.experiments.cli import main
from beetle_sim.experiments.train import TrainConfig, parse_overrides
from beetle_sim.model_files import assets_dir

TINY_PPO = ["--set", "n_steps=128", "--set", "batch_size=64", "--set", "n_epochs=2"]
TINY_RUN = ["--envs", "1", "--checkpoint-every", "256", "--eval-every", "256", "--eval-episodes", "2", "--no-progress"]


def _json(capsys) -> dict:
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_hyperparameters_are_typed_and_checked():
    assert parse_overrides("ppo", ["learning_rate=1e-3", "n_steps=64", "net_arch=32,16"]) == {
        "learning_rate": 1e-3,
        "n_steps": 64,
        "net_arch": (32, 16),
    }
    with pytest.raises(ValueError, match="NAME one of learning_rate"):
        parse_overrides("ppo", ["buffer_size=10"])
    with pytest.raises(ValueError, match="n_steps must be an integer, got 'many'"):
        parse_overrides("ppo", ["n_steps=many"])
    with pytest.raises(ValueError, match="positive layer widths"):
        parse_overrides("sac", ["net_arch=0"])
    with pytest.raises(ValueError, match="--action-space for dqn must be one of discrete"):
        TrainConfig(algo="dqn", action_space="continuous")
    assert TrainConfig(algo="sac").actions == "continuous" and TrainConfig().actions == "discrete"


def test_protocol_env_runs_beetles_through_consecutive_trials():
    env = ProtocolEnv(trials_per_beetle=3, max_time_s=5.0)
    env.reset(seed=0)
    seen = []
    for _ in range(7):
        seen.append((env.beetle.beetle_id, env.env.t_update, env.env.path.origin_mm[0] < 0))
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(1)
            done = terminated or truncated
        assert "is_success" in info
        env.reset()
    ids = [s[0] for s in seen]
    assert ids[0] == ids[1] == ids[2] and ids[3] == ids[4] == ids[5]
    assert [s[2] for s in seen[:4]] == [True, False, True, True]  # directions alternate within a beetle
    assert {s[1] for s in seen} <= {1.0, 1.5, 2.0}
    # The session carries on within a beetle: its stimulus count grows.
    assert env.beetle.session.stimuli_delivered > 0


def test_ppo_trains_writes_everything_and_resumes(tmp_path, capsys):
    out = tmp_path / "ppo"
    main(["train", "--algo", "ppo", "--timesteps", "512", *TINY_RUN, *TINY_PPO, "--out", str(out), "--json"])
    first = _json(capsys)
    assert first["timesteps"] == 512 and first["resumed_from"] == 0
    for name in ("config.json", "model.zip", "summary.json", "eval/evaluations.npz", "eval/best_model.zip"):
        assert (out / name).is_file(), name
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["ppo_256_steps.zip", "ppo_512_steps.zip"]
    assert list((out / "monitor").glob("*.monitor.csv")) and any((out / "tb").rglob("events.out.tfevents*"))
    config = json.loads((out / "config.json").read_text())
    assert config["config"]["hyperparameters"]["n_steps"] == 128 and config["config"]["action_space"] == "discrete"
    with zipfile.ZipFile(out / "model.zip") as archive:
        assert json.loads(archive.read(META_ENTRY))["algo"] == "ppo"

    # The same command with a larger budget resumes from the last checkpoint.
    main(["train", "--algo", "ppo", "--timesteps", "768", *TINY_RUN, *TINY_PPO, "--out", str(out), "--json"])
    second = _json(capsys)
    assert second["resumed_from"] == 512 and second["timesteps"] == 768
    assert (out / "eval" / "evaluations_before_512.npz").is_file()
    # Other arguments into the same folder are refused.
    with pytest.raises(SystemExit) as err:
        main(["train", "--algo", "ppo", "--timesteps", "768", *TINY_RUN, "--set", "n_epochs=3", "--out", str(out)])
    assert err.value.code == 2
    assert "holds a training run with other arguments" in capsys.readouterr().err


@pytest.mark.parametrize(("algo", "action_type"), [("sac", "continuous"), ("dqn", "discrete"), ("a2c", "discrete")])
def test_other_algorithms_train_briefly_and_load_as_controllers(tmp_path, capsys, algo, action_type):
    out = tmp_path / algo
    extra = ["--set", "learning_starts=64", "--set", "batch_size=32"] if algo in ("sac", "dqn") else []
    main(["train", "--algo", algo, "--timesteps", "256", *TINY_RUN, *extra, "--out", str(out), "--json"])
    assert _json(capsys)["timesteps"] >= 256
    controller = PolicyController(out / "model.zip")
    assert controller.action_type == action_type and controller.meta["algo"] == algo
    env = ProtocolEnv(action_type=action_type)
    obs, _ = env.reset(seed=0)
    env.step(controller.act(obs))


def test_policy_files_that_are_not_sb3_archives_are_refused(tmp_path):
    text = tmp_path / "policy.zip"
    text.write_text("not a zip")
    with pytest.raises(ValueError, match=r"not a stable-baselines3 archive \(not a zip file\)"):
        inspect_archive(text)
    bare = tmp_path / "bare.zip"
    with zipfile.ZipFile(bare, "w") as archive:
        archive.writestr("hello.txt", "hi")
    with pytest.raises(ValueError, match=r"not a stable-baselines3 archive \(no data, policy\.pth entry\)"):
        load_policy(bare)
    with pytest.raises(ValueError, match="does not exist"):
        load_policy(tmp_path / "missing.zip")


def test_the_shipped_policy_loads_and_steers(tmp_path):
    path = assets_dir() / "policies" / "ppo_sine_path.zip"
    controller = PolicyController(path)
    assert controller.action_type == "discrete" and controller.meta["algo"] == "ppo"
    env = ProtocolEnv(action_type="discrete", population_seed=0)
    obs, _ = env.reset(seed=0)
    done, steps = False, 0
    while not done:
        obs, _, terminated, truncated, info = env.step(controller.act(obs))
        done, steps = terminated or truncated, steps + 1
    assert info["outcome"] in ("reached", "left_floor", "timeout") and steps > 5
    assert np.isfinite(info["trajectory"]).all()


def test_evaluate_and_compare_run_the_replication_protocol(tmp_path, capsys):
    policy = assets_dir() / "policies" / "ppo_sine_path.zip"
    small = ["--beetles", "1", "--trials", "3", "--workers", "1", "--backend", "reduced", "--no-figures"]
    main(["evaluate", "--policy", str(policy), *small, "--out", str(tmp_path / "ev"), "--json"])
    evaluated = _json(capsys)
    assert evaluated["trials"] == 3 and set(evaluated["by_t_update"]) == {"1.0", "1.5", "2.0", "all"}
    for name in ("table_s2.csv", "comparison.md", "report.md", "summary.json"):
        assert (tmp_path / "ev" / name).is_file(), name
    assert "does not use Kp" in (tmp_path / "ev" / "report.md").read_text()
    assert evaluated["figures"] == [] and not list((tmp_path / "ev").glob("*.png"))  # --no-figures
    main(["sweep", *small, "--out", str(tmp_path / "pc"), "--json"])
    capsys.readouterr()
    folders = [str(tmp_path / "pc"), str(tmp_path / "ev")]
    main(["compare", *folders, "--kp", "0.5", "--out", str(tmp_path / "cmp"), "--json"])
    rows = _json(capsys)["rows"]
    assert {r["controller"] for r in rows} == {"pcontroller (reduced) Kp 0.5", f"policy {policy} (reduced)"}
    text = (tmp_path / "cmp" / "compare.md").read_text()
    assert "Fisher" in text and (tmp_path / "cmp" / "compare.csv").is_file()
    # A folder that is not a finished run is refused clearly.
    with pytest.raises(SystemExit):
        main(["compare", str(tmp_path / "pc"), str(tmp_path / "cmp")])
    assert "not a sweep or evaluate output folder" in capsys.readouterr().err


def test_training_is_deterministic_per_seed(tmp_path, capsys):
    for name in ("a", "b"):
        main(["train", "--algo", "ppo", "--timesteps", "256", *TINY_RUN, *TINY_PPO, "--out", str(tmp_path / name)])
    assert _same(_weights(tmp_path / "a" / "model.zip"), _weights(tmp_path / "b" / "model.zip"))


def test_batched_training_runs_and_logs(tmp_path, capsys):
    out = tmp_path / "batched"
    args = ["--vec", "batched", "--envs", "8", "--set", "n_steps=32", "--set", "batch_size=64"]
    main(["train", "--algo", "ppo", "--timesteps", "512", *args, *TINY_RUN[2:], "--out", str(out), "--json"])
    assert _json(capsys)["timesteps"] >= 512
    assert (out / "monitor" / "batched_from_0.monitor.csv").is_file() and (out / "model.zip").is_file()
    with pytest.raises(SystemExit):
        main(["train", "--vec", "batched", "--backend", "physics", "--out", str(tmp_path / "x")])
    assert "--vec batched steps the reduced backend only" in capsys.readouterr().err


def _shipped_policy_against_the_p_controller(tmp_path, capsys, profile: str) -> dict:
    """The replication protocol on the physics backend for both controllers on ``profile``'s
    beetle, compared at Kp 0.5: the rows by (controller, t_update)."""
    policy = assets_dir() / "policies" / "ppo_sine_path.zip"
    main(["sweep", "--profile", profile, "--out", str(tmp_path / "pc")])
    main(["evaluate", "--policy", str(policy), "--profile", profile, "--out", str(tmp_path / "ev")])
    capsys.readouterr()
    main(["compare", str(tmp_path / "pc"), str(tmp_path / "ev"), "--kp", "0.5", "--out", str(tmp_path / "c"), "--json"])
    return {(r["controller"].split()[0], r["t_update_s"]): r for r in _json(capsys)["rows"]}


@pytest.mark.slow
def test_shipped_ppo_reaches_the_p_controller_on_the_physics(tmp_path, capsys):
    """Issue 6's acceptance, on the beetle it was made for (``s1``, the default then)."""
    rows = _shipped_policy_against_the_p_controller(tmp_path, capsys, "s1")
    assert rows[("policy", "1.0")]["success_rate_pct"] >= rows[("pcontroller", "1.0")]["success_rate_pct"]


@pytest.mark.slow
def test_shipped_ppo_beats_the_p_controller_on_the_calibrated_beetle_at_every_t_update(tmp_path, capsys):
    """Issue 12's Done-when 8 on the default beetle: success over all trials at every t_update."""
    rows = _shipped_policy_against_the_p_controller(tmp_path, capsys, "calibrated")
    for t_update in ("1.0", "1.5", "2.0"):
        policy, pc = rows[("policy", t_update)], rows[("pcontroller", t_update)]
        assert policy["success_all_trials_pct"] >= pc["success_all_trials_pct"], t_update


def test_a_damaged_newest_checkpoint_resumes_from_the_one_before(tmp_path, capsys):
    out = tmp_path / "ppo"
    main(["train", "--algo", "ppo", "--timesteps", "512", *TINY_RUN, *TINY_PPO, "--out", str(out), "--json"])
    _json(capsys)
    newest = out / "checkpoints" / "ppo_512_steps.zip"
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])  # a crash mid-save
    main(["train", "--algo", "ppo", "--timesteps", "768", *TINY_RUN, *TINY_PPO, "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert json.loads(captured.out.strip().splitlines()[-1])["resumed_from"] == 256
    assert f"checkpoint {newest} is damaged" in captured.err
    assert not list((out / "checkpoints").glob("*.partial.*"))  # saves land whole, under their names


SEEDS_RUN = ["--envs", "1", "--checkpoint-every", "128", "--eval-every", "128", "--eval-episodes", "1", "--no-progress"]
"""With TINY_PPO: a checkpoint and an evaluation at every rollout (128 steps)."""


def _weights(path):
    return PolicyController(path).model.policy.state_dict()


def _files(folder):
    """A training folder's files, the TensorBoard event files by their folder (their names hold a
    time, a host and a process id)."""
    names = (p.relative_to(folder) for p in folder.rglob("*") if p.is_file())
    return sorted((n.parent if "tfevents" in n.name else n).as_posix() for n in names)


def _same(a, b) -> bool:
    return all((a[k] == b[k]).all() for k in a)


def test_seeds_train_on_ray_each_as_its_own_run_would(tmp_path, capsys):
    """``train --seeds`` on embedded Ray: seed S's folder holds what ``train --seed S`` writes,
    the same policy, streamed back by the workers; ``seeds.json`` sums the runs up."""
    multi, single = tmp_path / "multi", tmp_path / "single"
    args = ["--algo", "ppo", "--timesteps", "256", *SEEDS_RUN, *TINY_PPO]
    main(["train", *args, "--seeds", "3..4", "--workers", "2", "--out", str(multi), "--json"])
    result = _json(capsys)
    assert result["seeds"] == [3, 4] and set(result["runs"]) == {"3", "4"}
    main(["train", *args, "--seed", "4", "--out", str(single)])
    capsys.readouterr()
    for seed in (3, 4):
        folder = multi / f"seed_{seed}"
        assert _files(folder) == _files(single)
        assert not list(folder.rglob("*.partial"))
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["model"] == str(folder / "model.zip") and summary["timesteps"] == 256
        assert json.loads((folder / "config.json").read_text())["config"]["seed"] == seed
    assert _same(_weights(multi / "seed_4" / "model.zip"), _weights(single / "model.zip"))
    assert not _same(_weights(multi / "seed_3" / "model.zip"), _weights(single / "model.zip"))
    saved = json.loads((multi / "seeds.json").read_text())
    assert saved["last_eval_success_rate"].keys() == {"3", "4"} and saved["timesteps"] == 256


def test_seeds_cut_after_a_checkpoint_resume_from_it_as_one_run_does(tmp_path, capsys, monkeypatch):
    """A run trained on with a larger --timesteps, its driver stopped after the first checkpoint
    reached it (the rest of that run lost, as when it is killed), then the command given again:
    it resumes from that checkpoint and ends with the policy of one run resumed at the same
    steps. What the unit removed (the evaluation log ``train`` renames on resuming) is removed
    from the driver's folder too. Bad ranges name the flag."""
    from beetle_sim.executor import Executor
    from beetle_sim.experiments import train_seeds

    multi, single = tmp_path / "multi", tmp_path / "single"
    run = ["--algo", "ppo", *SEEDS_RUN, *TINY_PPO]
    args = [*run, "--seeds", "1..1", "--workers", "1", "--out", str(multi)]
    main(["train", *args, "--timesteps", "128"])
    stream = Executor.stream

    def cut(self, fn, units, cpus=1):
        for item in stream(self, fn, units, cpus):
            yield item
            raise KeyboardInterrupt  # after the first item: the 256-step checkpoint

    with monkeypatch.context() as m:
        m.setattr(Executor, "stream", cut)
        with pytest.raises(SystemExit) as stopped:
            main(["train", *args, "--timesteps", "384"])
    assert stopped.value.code == 130 and "rerun the same command to resume" in capsys.readouterr().err
    folder = multi / "seed_1"
    assert sorted(p.name for p in (folder / "checkpoints").iterdir()) == ["ppo_128_steps.zip", "ppo_256_steps.zip"]
    assert (folder / "eval" / "evaluations_before_128.npz").is_file()
    assert not (folder / "eval" / "evaluations.npz").exists()  # renamed by the unit: gone here too
    main(["train", *args, "--timesteps", "384", "--json"])
    assert _json(capsys)["runs"]["1"]["resumed_from"] == 256
    one = [*run, "--seed", "1", "--out", str(single)]
    for steps in ("128", "256", "384"):
        main(["train", *one, "--timesteps", steps])
    capsys.readouterr()
    assert _same(_weights(folder / "model.zip"), _weights(single / "model.zip"))
    files, steps = train_seeds.snapshot(folder, "ppo")
    assert steps == 384 and files.keys() >= {"config.json", "checkpoints/ppo_384_steps.zip"}
    assert "checkpoints/ppo_256_steps.zip" not in files
    for bad in ("4..2", "x..3", "3", "-1..2"):
        with pytest.raises(SystemExit):
            main(["train", "--seeds", bad, "--out", str(tmp_path / "bad")])
        assert "--seeds" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["train", "--seeds", "0..1", "--seed", "2", "--out", str(tmp_path / "bad")])
    assert "not allowed with argument" in capsys.readouterr().err
    for flag in (["--workers", "2"], ["--address", "127.0.0.1:6390"]):  # one seed: nothing to spread
        with pytest.raises(SystemExit):
            main(["train", "--seed", "2", *flag, "--out", str(tmp_path / "bad")])
        assert "--workers and --address spread several --seeds over Ray" in capsys.readouterr().err
