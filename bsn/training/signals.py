"""Stop signals held until the training step under way is over.

A Ctrl-C (SIGINT) or SIGTERM normally raises KeyboardInterrupt wherever Python happens to be: in
the middle of a step (the transition stored but the step not counted, the critics stepped but not
the actor), so the checkpoint saved on the way out is of a state no uninterrupted run passes
through, and the resumed run does not continue exactly. `HeldSignals` records the signal instead,
and `deliver()`, called between two steps, hands it to the handler that was installed before (which
raises KeyboardInterrupt there, or does what bsn compare's and the CLI's handlers do). A third signal
while one is held is delivered at once: a way out of a step that never ends.

`stop_on_sigterm` is that handler for SIGTERM, around `bsn train` and `bsn compare`.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable
from contextlib import contextmanager

HELD = (signal.SIGINT, signal.SIGTERM)
AT_ONCE_AFTER = 3  # signals received while held: the third is not held


class HeldSignals:
    def __init__(self):
        self.pending: list[int] = []
        self._previous: dict[int, object] = {}

    def __enter__(self) -> HeldSignals:
        if threading.current_thread() is threading.main_thread():  # only the main thread may set handlers
            for signum in HELD:
                self._previous[signum] = signal.getsignal(signum)
                signal.signal(signum, self._hold)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous = {}
        if exc[0] is None:
            self.deliver()  # a signal held in the last step still stops the run, with the old handlers

    def _hold(self, signum, frame) -> None:
        self.pending.append(signum)
        if len(self.pending) >= AT_ONCE_AFTER:
            self.pending.clear()
            raise KeyboardInterrupt

    def deliver(self) -> None:
        """Hand a held signal (one: a terminal's Ctrl-C may arrive twice) to the handler that was there before."""
        if not self.pending:
            return
        signum = self.pending[0]
        self.pending.clear()
        handler = self._previous.get(signum, signal.getsignal(signum))
        if callable(handler):
            handler(signum, None)
        elif handler == signal.SIG_DFL:
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            signal.signal(signum, signal.SIG_DFL)  # SIGTERM's default: end the process, now between steps
            os.kill(os.getpid(), signum)


@contextmanager
def stop_on_sigterm(on_first: Callable[[], None] | None = None, on_exit: Callable[[], None] | None = None):
    """SIGTERM (from `timeout`, `kill`, a batch scheduler ending a job) stops training as Ctrl-C
    does: the run saves a checkpoint and can be resumed, instead of losing what it did since the
    last one. Only the first SIGTERM does: `timeout` sends one to the command and another to its
    process group, and a second KeyboardInterrupt would cut that checkpoint short (SIGKILL still
    ends it at once). The KeyboardInterrupt can be lost (library code with a bare `except:` may
    swallow it; it happened once in a study run), so the first signal is also recorded: the list
    this yields is non-empty from then on, for the trainer's `should_stop` to read every step, and
    `on_first` is called. The previous handler comes back afterwards (the CLI also runs inside
    tests), and `on_exit` is called."""
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():  # only the main thread may set one
        yield received
        return

    def first_only(signum, frame) -> None:
        if not received:
            received.append(signum)
            if on_first is not None:
                on_first()
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, first_only)
    try:
        yield received
    finally:
        signal.signal(signal.SIGTERM, previous)
        if on_exit is not None:
            on_exit()
