"""Training progress: a rich bar on a terminal, plain lines elsewhere (nohup, CI, a scheduler's log).

Both show the step, steps/s, the last evaluation return and the ETA. Where the output is not a
terminal a bar cannot redraw (rich then prints nothing until the end), so a line is printed every
`line_every_s` seconds instead.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

LINE_EVERY_S = 60.0


class Progress:
    def __init__(
        self,
        total: int,
        start: int,
        enabled: bool,
        stream: TextIO | None = None,
        line_every_s: float = LINE_EVERY_S,
    ):
        self.enabled, self.total, self.start = enabled, total, start
        self.stream = stream or sys.stdout
        self.t0 = self._last_line = time.perf_counter()
        self.line_every_s = line_every_s
        self.bar = None
        if not enabled or not self.stream.isatty():
            return
        from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeRemainingColumn
        from rich.progress import Progress as RichProgress

        self.bar = RichProgress(
            TextColumn("[bold]train"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]} steps/s"),
            TextColumn("eval {task.fields[ret]}"),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            refresh_per_second=2,
        )
        self.task = self.bar.add_task("train", total=total, completed=start, rate="-", ret="-")

    def __enter__(self):
        if self.bar is not None:
            self.bar.__enter__()
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(*exc)

    def update(self, step: int, last_return: float | None) -> None:
        if not self.enabled or step % 100:
            return
        now = time.perf_counter()
        rate = (step - self.start) / max(now - self.t0, 1e-9)
        ret = "-" if last_return is None else f"{last_return:.0f}"
        if self.bar is not None:
            self.bar.update(self.task, completed=step, rate=f"{rate:.0f}", ret=ret)
            return
        if now - self._last_line < self.line_every_s and step < self.total:
            return
        self._last_line = now
        eta = (self.total - step) / rate if rate > 0 else float("inf")
        print(
            f"train: step {step:,}/{self.total:,} ({step / self.total:.0%}), {rate:.0f} steps/s, "
            f"last eval {ret}, ETA {_duration(eta)}",
            file=self.stream,
            flush=True,
        )


def _duration(seconds: float) -> str:
    if seconds == float("inf"):
        return "-"
    minutes, secs = divmod(int(round(seconds)), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m" if hours else f"{minutes}m{secs:02d}s"
