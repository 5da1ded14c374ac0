"""How train.compile / precision / device `auto` resolve on this machine and others, and what a run records."""

import json

import pytest
import torch
from typer.testing import CliRunner

from bsn.runs.run_dir import CsvLog
from bsn.spec.models import TrainConfig
from bsn.training import runtime
from bsn.training.trainer import TrainingError, planned_updates, train
from bsn_cli.main import app
from conftest import TINY_HOPPER


@pytest.fixture
def machine(monkeypatch):
    """Pretend the machine has (or lacks) native bf16 and a C++ compiler."""

    def set_machine(native: bool, compiler: bool = True):
        monkeypatch.setattr(runtime, "cpu_has_native_bf16", lambda: native)
        monkeypatch.setattr(runtime, "compiler_missing", lambda device: None if compiler else "no C++ compiler found")

    return set_machine


def test_auto_compiles_only_runs_long_enough_to_repay_it(machine):
    machine(native=False)
    short = runtime.resolve("auto", "auto", "cpu", planned_updates=runtime.COMPILE_MIN_UPDATES - 1)
    long = runtime.resolve("auto", "auto", "cpu", planned_updates=runtime.COMPILE_MIN_UPDATES)
    unknown = runtime.resolve("auto", "auto", "cpu", planned_updates=None)
    assert (short.compile, long.compile, unknown.compile) == (False, True, False)
    assert "too few to repay" in short.compile_reason and "repay compiling" in long.compile_reason
    assert runtime.resolve(True, "auto", "cpu", 10).compile and not runtime.resolve(False, "auto", "cpu", 10**6).compile


def test_auto_stays_eager_without_a_compiler(machine):
    machine(native=True, compiler=False)
    resolved = runtime.resolve("auto", "auto", "cpu", planned_updates=10**6)
    assert not resolved.compile and "no C++ compiler" in resolved.compile_reason
    assert resolved.precision == "float32"  # bf16 pays only compiled


@pytest.mark.parametrize(
    ("native", "compiled", "expected"),
    [(True, True, "bfloat16"), (True, False, "float32"), (False, True, "float32"), (False, False, "float32")],
)
def test_auto_precision_is_bf16_only_where_native_and_compiled(machine, native, compiled, expected):
    machine(native=native)
    resolved = runtime.resolve(compiled, "auto", "cpu", planned_updates=10**6)
    assert resolved.precision == expected and resolved.native_bf16 == native


def test_explicit_bf16_where_emulated_warns_and_still_runs(machine):
    machine(native=False)
    resolved = runtime.resolve(False, "bfloat16", "cpu", planned_updates=100)
    assert resolved.precision == "bfloat16"
    assert "WARNING" in resolved.precision_reason and "emulated" in resolved.precision_reason
    assert "15x slower" in resolved.precision_reason
    machine(native=True)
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
        (2, 16, 3.2, 6),
        (3, 2, 2.0, 1),  # never fewer than one thread, even on a full machine
        (1, 8, 7.6, 1),
    ],
)
def test_threads_per_worker_leave_the_cores_other_processes_keep_busy(workers, cores, busy, expected):
    threads, why = runtime.threads_per_worker(workers, cores=cores, busy=busy)
    assert threads == expected
    assert f"{cores} cores" in why and f"{expected} torch thread" in why
    assert ("kept busy by other processes" in why) == (round(busy) > 0)


def test_busy_cores_is_the_busy_share_of_the_cpu_time_between_two_samples(monkeypatch):
    samples = iter([(1_000, 10_000), (1_300, 10_400)])  # (busy, total) jiffies: 300 of 400 busy
    monkeypatch.setattr(runtime, "_cpu_times", lambda: next(samples))
    monkeypatch.setattr(runtime.os, "cpu_count", lambda: 4)
    assert runtime.busy_cores(sample_s=0) == pytest.approx(3.0)  # 75% of 4 cores


def test_busy_cores_reads_this_machine():
    times = runtime._cpu_times()
    if times is not None:  # Linux: /proc/stat
        busy, total = times
        assert 0 <= busy <= total and total > 0
    assert 0.0 <= runtime.busy_cores(sample_s=0.2) <= (runtime.os.cpu_count() or 1) + 1e-9
    assert 1 <= runtime.usable_cores() <= (runtime.os.cpu_count() or 1)


def test_a_run_beside_a_busy_core_takes_only_the_free_ones(write_spec, tmp_path, monkeypatch):
    monkeypatch.setattr(runtime, "usable_cores", lambda: 2)
    monkeypatch.setattr(runtime, "busy_cores", lambda: 1.0)  # another training holds one of the two cores
    spec = write_spec(TINY_HOPPER + "train: {random_steps: 50, learning_starts: 50, batch_size: 16, eval_every: 100}\n")
    messages, before = [], torch.get_num_threads()
    try:
        result = train(spec, steps=60, run_dir=tmp_path / "run", progress=False, log=messages.append)
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
    config = json.loads((result.run_dir / "config.json").read_text())
    assert config["threads"] == 1 and config["runtime"]["threads"] == 1
    assert "threads: 2 cores, ~1 kept busy by other processes: 1 torch thread per run (threads= to choose)" in messages
