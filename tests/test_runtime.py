"""How train.compile / precision / device `auto` resolve on this machine and others, and what a run records."""

import json

import pytest
import torch
from typer.testing import CliRunner

from bsn import machine
from bsn.spec.models import TrainConfig
from bsn.storage.run_dir import CsvLog
from bsn.training import runtime
from bsn.training.trainer import TrainingError, planned_updates, resume, train
from bsn_cli.main import app
from conftest import TINY_HOPPER


@pytest.fixture
def pretend(monkeypatch):
    """Pretend the machine has (or lacks) native bf16 and a C++ compiler."""

    def set_machine(native: bool, compiler: bool = True):
        monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: native)
        monkeypatch.setattr(runtime, "compiler_missing", lambda device: None if compiler else "no C++ compiler found")

    return set_machine


def test_auto_compiles_only_runs_long_enough_to_repay_it(pretend):
    pretend(native=False)
    short = runtime.resolve("auto", "auto", "cpu", planned_updates=runtime.COMPILE_MIN_UPDATES - 1)
    long = runtime.resolve("auto", "auto", "cpu", planned_updates=runtime.COMPILE_MIN_UPDATES)
    unknown = runtime.resolve("auto", "auto", "cpu", planned_updates=None)
    assert (short.compile, long.compile, unknown.compile) == (False, True, False)
    assert "too few to repay" in short.compile_reason and "repay compiling" in long.compile_reason
    assert runtime.resolve(True, "auto", "cpu", 10).compile and not runtime.resolve(False, "auto", "cpu", 10**6).compile


def test_auto_stays_eager_without_a_compiler(pretend):
    pretend(native=True, compiler=False)
    resolved = runtime.resolve("auto", "auto", "cpu", planned_updates=10**6)
    assert not resolved.compile and "no C++ compiler" in resolved.compile_reason
    assert resolved.precision == "float32"  # bf16 pays only compiled


@pytest.mark.parametrize(
    ("native", "compiled", "expected"),
    [(True, True, "bfloat16"), (True, False, "float32"), (False, True, "float32"), (False, False, "float32")],
)
def test_auto_precision_is_bf16_only_where_native_and_compiled(pretend, native, compiled, expected):
    pretend(native=native)
    resolved = runtime.resolve(compiled, "auto", "cpu", planned_updates=10**6)
    assert resolved.precision == expected and resolved.native_bf16 == native


def test_explicit_bf16_where_emulated_warns_and_still_runs(pretend):
    pretend(native=False)
    resolved = runtime.resolve(False, "bfloat16", "cpu", planned_updates=100)
    assert resolved.precision == "bfloat16"
    assert "WARNING" in resolved.precision_reason and "emulated" in resolved.precision_reason
    assert "15x slower" in resolved.precision_reason
    pretend(native=True)
    assert "WARNING" not in runtime.resolve(False, "bfloat16", "cpu", 100).precision_reason


def test_this_machine_is_described():
    resolved = runtime.resolve("auto", "auto", "auto", planned_updates=0)
    assert resolved.cpu_model and resolved.cpu_capability == torch.backends.cpu.get_cpu_capability()
    assert resolved.threads == torch.get_num_threads()
    assert resolved.device == ("cuda" if torch.cuda.is_available() else "cpu")


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without a GPU")
def test_cuda_without_a_gpu_is_a_clear_error(write_spec, tmp_path):
    with pytest.raises(runtime.DeviceError, match="no CUDA device"):
        runtime.resolve_device("cuda")
    spec = write_spec(TINY_HOPPER)
    result = CliRunner().invoke(app, ["train", str(spec), "--steps", "10", "--device", "cuda", "--no-progress"])
    assert result.exit_code == 1 and "no CUDA device is available" in result.stderr
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert not (tmp_path / "runs").exists()


def test_planned_updates_counts_from_learning_starts_and_the_resume_step():
    cfg = TrainConfig(learning_starts=5_000, utd_ratio=2)
    assert planned_updates(cfg, 100_000) == (100_000 - 5_000 + 1) * 2
    assert planned_updates(cfg, 100_000, from_step=60_000) == 40_000 * 2
    assert planned_updates(cfg, 3_000) == 0


def test_a_run_records_what_ran_and_says_why(write_spec, tmp_path):
    spec = write_spec(TINY_HOPPER + "train: {random_steps: 50, learning_starts: 50, batch_size: 16, eval_every: 100}\n")
    messages = []
    result = train(spec, steps=100, run_dir=tmp_path / "run", threads=1, progress=False, log=messages.append)
    ran = json.loads((result.run_dir / "config.json").read_text())["runtime"]
    assert ran["compile"] is False and ran["precision"] == "float32" and ran["device"] == "cpu"
    assert ran["threads"] == 1 and ran["cpu_model"] == runtime.cpu_model()
    assert any(m.startswith("update: eager, float32, on cpu") for m in messages)
    assert any("train.compile=auto: eager, 51 updates are too few" in m for m in messages)


def test_unknown_device_or_precision_is_an_error(write_spec, tmp_path):
    with pytest.raises(TrainingError, match="device"):
        train(write_spec(TINY_HOPPER), steps=10, run_dir=tmp_path / "r", device="tpu", progress=False)


def test_a_metric_without_a_column_is_an_error(tmp_path):
    log = CsvLog(tmp_path / "metrics.csv")
    log.write({"step": 1, "losses/critic": 0.5})
    with pytest.raises(ValueError, match="losses/typo"):
        log.write({"step": 2, "losses/typo": 0.1})


@pytest.mark.parametrize(
    ("workers", "cores", "busy", "expected"),
    [
        (1, 2, 0.0, 2),  # an idle machine: every core
        (2, 2, 0.0, 1),  # split among the workers
        (1, 2, 1.0, 1),  # another run holds one of the two cores (the 13x oversubscription case)
        (1, 2, 0.4, 2),  # background noise is not a busy core
        (1, 4, 1.6, 2),  # 1.6 busy cores hold two
        (1, 4, 0.5, 3),  # half a core counts as one
        (2, 16, 3.2, 6),
        (3, 2, 2.0, 1),  # never fewer than one thread, even on a full machine
        (1, 8, 7.6, 1),
    ],
)
def test_threads_per_worker_leave_the_cores_other_processes_keep_busy(workers, cores, busy, expected):
    threads, why = machine.threads_per_worker(workers, cores=cores, busy=busy)
    assert threads == expected
    assert f"{cores} cores" in why and f"{expected} torch thread" in why
    assert ("kept busy by other processes" in why) == (busy >= 0.5)


PROC_STAT_LINES = (
    "cpu  {sum}\n"  # the all-cores line, which must not be counted again
    "cpu0 {a} 0 {b} {idle0} {io0} 0 0 {steal} 7 0\n"
    "cpu1 {user1} 0 100 {idle1} 0 0 0 0 0 0\n"
    "cpu2 900 0 100 {idle2} 0 0 0 0 0 0\n"  # outside the affinity mask below
    "intr 12345 0 0\nctxt 999\n"
)


def _proc_stat(a, b, idle0, io0, steal, idle1, idle2, user1=100):
    fields = dict(a=a, b=b, idle0=idle0, io0=io0, steal=steal, idle1=idle1, idle2=idle2, user1=user1)
    return PROC_STAT_LINES.format(sum="1 2 3 4 5 6 7 8", **fields)


def test_cpu_times_sum_the_per_core_lines_of_the_usable_cores(tmp_path, monkeypatch):
    stat = tmp_path / "stat"
    stat.write_text(_proc_stat(a=300, b=50, idle0=1_000, io0=40, steal=10, idle1=800, idle2=0))
    monkeypatch.setattr(machine, "PROC_STAT", str(stat))
    # cpu0: busy user+system+steal 360 (the guest column is already in user's), idle+iowait 1,040;
    # cpu1: busy 200, idle 800. cpu2 and the all-cores line are not counted.
    assert machine._cpu_times({0, 1}) == (360 + 200, 1_400 + 1_000)
    assert machine._cpu_times({1}) == (200, 1_000)
    stat.write_text("cpu0 1 2\n")  # a line too short to read
    assert machine._cpu_times({0}) is None
    monkeypatch.setattr(machine, "PROC_STAT", str(tmp_path / "missing"))
    assert machine._cpu_times({0}) is None


def test_busy_cores_is_the_busy_share_of_the_usable_cores_between_two_samples(tmp_path, monkeypatch):
    stat = tmp_path / "stat"
    monkeypatch.setattr(machine, "PROC_STAT", str(stat))
    monkeypatch.setattr(machine.os, "sched_getaffinity", lambda pid: {0, 1})
    slept = []

    def sleep(seconds):  # half a second at 100 jiffies/s: cpu0 busy 50 of 50, cpu1 25 of 50; cpu2 is not ours
        slept.append(seconds)
        stat.write_text(_proc_stat(a=350, b=0, idle0=1_000, io0=0, steal=0, user1=125, idle1=825, idle2=0))

    stat.write_text(_proc_stat(a=300, b=0, idle0=1_000, io0=0, steal=0, idle1=800, idle2=0))
    monkeypatch.setattr("time.sleep", sleep)
    monkeypatch.setattr("time.process_time", iter([10.0, 10.0]).__next__)  # this process idle meanwhile
    monkeypatch.setattr("time.monotonic", iter([0.0, 0.5]).__next__)
    assert machine.busy_cores(sample_s=0.5) == pytest.approx(1.5)  # what was busy before the first sample is not
    assert slept == [0.5]


def test_busy_cores_leaves_out_this_process_own_cpu_time(tmp_path, monkeypatch):
    stat = tmp_path / "stat"
    monkeypatch.setattr(machine, "PROC_STAT", str(stat))
    monkeypatch.setattr(machine.os, "sched_getaffinity", lambda pid: {0, 1})
    stat.write_text(_proc_stat(a=300, b=0, idle0=1_000, io0=0, steal=0, idle1=800, idle2=0))
    busy_both = _proc_stat(a=350, b=0, idle0=1_000, io0=0, steal=0, user1=150, idle1=800, idle2=0)
    monkeypatch.setattr("time.sleep", lambda s: stat.write_text(busy_both))  # both cores busy
    monkeypatch.setattr("time.process_time", iter([10.0, 10.5]).__next__)  # half a core of it was ours
    monkeypatch.setattr("time.monotonic", iter([0.0, 0.5]).__next__)
    assert machine.busy_cores(sample_s=0.5) == pytest.approx(1.0)


def test_busy_cores_reads_this_machine():
    assert 0.0 <= machine.busy_cores(sample_s=0.2) <= machine.os.cpu_count()


@pytest.mark.parametrize(
    ("affinity", "v2", "v1", "expected"),
    [
        ({0, 1, 2, 3}, None, None, 4),  # no cgroup limit: the affinity mask
        ({0, 1, 2, 3}, "max 100000", None, 4),  # cgroup v2, unlimited
        ({0, 1, 2, 3}, "150000 100000", None, 2),  # docker --cpus=1.5: two threads' worth, rounded up
        ({0, 1, 2, 3}, "50000 100000", None, 1),
        ({0, 1}, "800000 100000", None, 2),  # a quota above the mask: the mask
        ({0, 1, 2, 3}, None, ("100000", "100000"), 1),  # cgroup v1
        ({0, 1, 2, 3}, None, ("-1", "100000"), 4),  # cgroup v1, unlimited
    ],
)
def test_usable_cores_are_the_affinity_mask_capped_by_the_cgroup_quota(
    tmp_path, monkeypatch, affinity, v2, v1, expected
):
    monkeypatch.setattr(machine.os, "sched_getaffinity", lambda pid: affinity)
    for name, text in (
        ("CGROUP_V2_CPU_MAX", v2),
        ("CGROUP_V1_CPU_QUOTA", v1 and v1[0]),
        ("CGROUP_V1_CPU_PERIOD", v1 and v1[1]),
    ):
        path = tmp_path / name
        if text is not None:
            path.write_text(text + "\n")
        monkeypatch.setattr(machine, name, str(path))
    assert machine.usable_cores() == expected


def test_a_run_beside_a_busy_core_takes_only_the_free_ones(write_spec, tmp_path, monkeypatch):
    monkeypatch.setattr(machine, "usable_cores", lambda: 2)
    monkeypatch.setattr(machine, "busy_cores", lambda: 1.0)  # another training holds one of the two cores
    spec = write_spec(TINY_HOPPER + "train: {random_steps: 50, learning_starts: 50, batch_size: 16, eval_every: 100}\n")
    messages, before = [], torch.get_num_threads()
    try:
        result = train(spec, steps=60, run_dir=tmp_path / "run", progress=False, log=messages.append)
        assert torch.get_num_threads() == 1
        monkeypatch.setattr(machine, "busy_cores", lambda: 0.0)  # the other training has ended
        resume(result.run_dir, steps=80, progress=False, log=messages.append)
        assert torch.get_num_threads() == 1  # a resumed run continues with its own count
    finally:
        torch.set_num_threads(before)
    config = json.loads((result.run_dir / "config.json").read_text())
    assert config["threads"] == 1 and [r["threads"] for r in config["runtime_history"]] == [1, 1]
    assert "threads: 2 cores, ~1 kept busy by other processes: 1 torch thread per run (threads= to choose)" in messages
