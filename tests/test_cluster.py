"""The sweep on a two-node Ray cluster inside this machine (``ray.cluster_utils.Cluster``): the
same table as one process, a node lost mid-sweep loses no trial, a killed driver resumes, and a
worker with another beetle-sim is refused."""

import os
import signal
import subprocess
import sys
import time

import pytest
import ray
from ray.cluster_utils import Cluster

from beetle_sim import executor as executor_module
from beetle_sim.executor import Executor
from beetle_sim.experiments.cli import main
from beetle_sim.experiments.protocol import SweepConfig
from beetle_sim.experiments.sweep import run_sweep
from tests.test_executor import _worker_pid

SMALL = ["--beetles", "6", "--trials", "3", "--backend", "reduced", "--no-figures"]  # the tables are compared
CONFIG = SweepConfig(beetles=6, trials=3, backend="reduced")
EXE = [sys.executable, "-m", "beetle_sim.experiments.cli"]
# Nodes that die are noticed within about a second (the default health check takes ~30 s).
FAST_FAILURE = {"health_check_period_ms": 200, "health_check_failure_threshold": 3, "health_check_timeout_ms": 500}


@pytest.fixture(scope="module")
def cluster():
    c = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 0, "include_dashboard": False, "_system_config": FAST_FAILURE},
    )
    for _ in range(2):
        c.add_node(num_cpus=1)
    c.wait_for_nodes()
    yield c
    ray.shutdown()
    c.shutdown()


@pytest.fixture(scope="module")
def one_process(tmp_path_factory):
    """The reference: the same sweep in one process, without Ray."""
    out = tmp_path_factory.mktemp("one") / "sweep"
    main(["sweep", *SMALL, "--workers", "1", "--out", str(out)])
    return (out / "table_s2.csv").read_text()


def _records(out) -> int:
    """Record lines written so far, every beetle's file together."""
    folder = out / "records"
    return sum(len(p.read_text().splitlines()) for p in folder.iterdir()) if folder.is_dir() else 0


def test_a_cluster_sweep_equals_the_one_process_sweep(cluster, one_process, tmp_path):
    out = tmp_path / "sweep"
    main(["sweep", *SMALL, "--address", cluster.address, "--out", str(out)])
    assert (out / "table_s2.csv").read_text() == one_process
    assert _records(out) == 6 * 3  # every trial written once, by the driver


def test_a_node_removed_mid_sweep_loses_no_trial(cluster, one_process, tmp_path):
    out = tmp_path / "sweep"
    seen, removed = [], []

    def progress(n: int) -> None:
        seen.append(n)
        if len(seen) == 3 and not removed:  # the second record is in: kill a node that holds work
            node = next(iter(cluster.worker_nodes))
            cluster.remove_node(node, allow_graceful=False)
            removed.append(node)

    run_sweep(CONFIG, out, Executor(2, cluster.address), progress=progress)
    assert removed, "the sweep ended before a node could be removed"
    cluster.add_node(num_cpus=1)  # back to two worker nodes for the tests after
    cluster.wait_for_nodes()
    main(["sweep", *SMALL, "--address", cluster.address, "--out", str(out)])  # a rerun finds all done
    assert (out / "table_s2.csv").read_text() == one_process
    assert _records(out) == 6 * 3


def test_a_driver_killed_mid_sweep_resumes_to_the_same_table(cluster, one_process, tmp_path):
    out = tmp_path / "sweep"
    args = [*EXE, "sweep", *SMALL, "--address", cluster.address, "--out", str(out)]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if _records(out) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert _records(out) < 6 * 3
    subprocess.run(args, check=True, capture_output=True)
    assert (out / "table_s2.csv").read_text() == one_process
    assert _records(out) == 6 * 3


@pytest.mark.parametrize("field", ["version", "source_sha256", "assets_sha256"])
def test_a_worker_with_another_beetle_sim_is_refused_naming_both(cluster, tmp_path, monkeypatch, capsys, field):
    mine = executor_module.fingerprint()
    driver = {**mine, field: "0.0.0-other" if field == "version" else "f" * 64}
    monkeypatch.setattr(executor_module, "fingerprint", lambda: driver)
    ray.shutdown()  # the start-up check runs when the driver joins
    with pytest.raises(SystemExit) as exit_info:
        main(["sweep", *SMALL, "--address", cluster.address, "--out", str(tmp_path / "sweep")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    for who, print_ in (("runs", mine), ("the driver", driver)):
        source, assets = print_["source_sha256"][:12], print_["assets_sha256"][:12]
        assert f"{who} beetle-sim {print_['version']} with source {source} and assets {assets}" in err
    assert len(err.splitlines()) == 1
    assert not (tmp_path / "sweep").exists()  # refused before anything was written


def test_embedded_workers_start_their_own_instance_beside_a_running_cluster(cluster, monkeypatch):
    """`ray start` (and this module's Cluster) record the cluster as the machine's latest, which a
    bare ``ray.init()`` joins; ``--workers 2`` without ``--address`` must still run on an
    instance of its own with two CPUs, not fail joining that one (Ray refuses ``num_cpus``
    there) nor put its work on it."""
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    ray.shutdown()
    with Executor(2) as ex:
        assert ex.nodes() == [2]
        assert ray.get_runtime_context().gcs_address != cluster.address
        assert {item for _, item in ex.stream(_worker_pid, [0.0, 0.0])} - {os.getpid()}  # ran on its workers
