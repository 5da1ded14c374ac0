"""The training progress bar (rich): steps, steps/s, the last evaluation return and the ETA."""

from __future__ import annotations

import time


class Progress:
    """A rich progress bar with steps/s, the last evaluation return and the ETA."""

    def __init__(self, total: int, start: int, enabled: bool):
        self.enabled = enabled
        if not enabled:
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
        self.start, self.t0 = start, time.perf_counter()

    def __enter__(self):
        if self.enabled:
            self.bar.__enter__()
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self.bar.__exit__(*exc)

    def update(self, step: int, last_return: float | None) -> None:
        if not self.enabled or step % 100:
            return
        rate = (step - self.start) / max(time.perf_counter() - self.t0, 1e-9)
        self.bar.update(
            self.task, completed=step, rate=f"{rate:.0f}", ret="-" if last_return is None else f"{last_return:.0f}"
        )
