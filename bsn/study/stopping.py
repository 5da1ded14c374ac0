"""How a sweep stops cleanly (Ctrl-C, or SIGTERM from `timeout` or a batch scheduler): the state of
a worker process, the flag the sweep sets for its workers, and the window in which it starts them.
`bsn compare` and the workers it spawns share this module; HeldSignals (bsn.training.signals) then
keeps a signal from landing inside a training step."""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

# A worker process's state for a clean stop (Ctrl-C, or SIGTERM from `timeout` or a batch
# scheduler): the first signal interrupts the run under way, which saves a checkpoint; later ones
# are ignored, so they cannot cut that checkpoint short; a job handed over after it never starts.
_stopping = False
_running = False
# A byte the sweep sets to 1 when it stops: a worker still starting up ignores Ctrl-C (see
# ctrl_c_held), so the signal the sweep sends it may be lost; this tells it too. Shared memory
# read without a lock: a signal landing mid-read cannot leave it in a wrong state, as it can a
# multiprocessing Event's semaphore.
_stop_flag = None
# Seconds a stopping sweep gives its workers to see the flag before it signals them.
STOP_GRACE_S = 5.0


def on_stop_signal(signum, frame) -> None:
    global _stopping
    if _stopping:
        return
    _stopping = True
    if _running:
        raise KeyboardInterrupt


def set_stop_requested(stop: bool) -> None:
    """Ask the runs of this process to stop at their next step (True), or clear that (False). A
    signal handler's KeyboardInterrupt can be swallowed by library code; this flag cannot."""
    global _stopping
    _stopping = stop


def stop_asked() -> bool:
    """Has this process been asked to stop (a signal, set_stop_requested, or the sweep's flag)?"""
    global _stopping
    if not _stopping and _stop_flag is not None and _stop_flag.value:
        # A run that stops on the flag saves its checkpoint next; the signal the sweep sends right
        # after setting it must find the stop recorded, or its KeyboardInterrupt cuts that save
        # short (the run is then marked interrupted with no checkpoint of its stop).
        _stopping = True
    return _stopping


def worker_init(stop_flag=None) -> None:
    """A worker process's start (the pool's initializer): the sweep's stop flag, and the handlers."""
    global _stop_flag
    _stop_flag = stop_flag
    signal.signal(signal.SIGINT, on_stop_signal)
    signal.signal(signal.SIGTERM, on_stop_signal)
    # A worker starts with Ctrl-C blocked (ctrl_c_held): one that arrived since is delivered here.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@contextmanager
def running_job():
    """Marks a job under way in this process: a stop signal now interrupts it (KeyboardInterrupt)."""
    global _running
    _running = True
    try:
        yield
    finally:
        _running = False


@contextmanager
def ctrl_c_held():
    """A Ctrl-C (SIGINT) that lands in here is held, not lost: it takes effect on leaving, in this
    process and in the processes started in here, which inherit the blocked signal mask and see it
    once worker_init has set their handler (one landing while a worker imports torch would
    otherwise print a traceback from each). Threads started in here inherit the block too. The
    signal may still reach another thread of this process, whose handler then runs in the main
    thread: meanwhile that handler only records it, so no KeyboardInterrupt cuts a start-up short.
    SIGTERM is left alone."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    # Started later, multiprocessing's resource tracker would unblock SIGINT here as it starts.
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    arrived = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: arrived.append(signum))
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # one pending goes to `previous` now
        if arrived:
            signal.raise_signal(signal.SIGINT)
