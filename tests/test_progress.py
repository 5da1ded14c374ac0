"""Progress where the output is not a terminal: plain lines at a steady interval, none when disabled."""

import io

from bsn.training.progress import Progress


def test_a_log_that_is_not_a_terminal_gets_plain_progress_lines():
    out = io.StringIO()  # isatty() is False, as under nohup or in CI
    with Progress(1_000, 0, enabled=True, stream=out, line_every_s=0.0) as bar:
        bar.update(50, None)  # between the 100-step marks: nothing
        bar.update(100, None)
        bar.update(500, 123.4)
        bar.update(1_000, 250.0)
    lines = out.getvalue().splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("train: step 100/1,000 (10%), ") and "last eval -, ETA " in lines[0]
    assert "step 500/1,000 (50%)" in lines[1] and "last eval 123" in lines[1]
    assert lines[2].startswith("train: step 1,000/1,000 (100%)") and lines[2].endswith("ETA 0m00s")


def test_lines_come_at_the_interval_and_the_last_step_always_prints():
    out = io.StringIO()
    bar = Progress(1_000, 0, enabled=True, stream=out, line_every_s=3600.0)
    for step in range(100, 1_001, 100):
        bar.update(step, None)
    assert out.getvalue().splitlines() == [out.getvalue().splitlines()[-1]]
    assert "step 1,000/1,000" in out.getvalue()
    quiet = io.StringIO()
    Progress(1_000, 0, enabled=False, stream=quiet, line_every_s=0.0).update(1_000, 1.0)
    assert quiet.getvalue() == ""
