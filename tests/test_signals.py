"""stop_on_sigterm: how `bsn train` and `bsn compare` take a SIGTERM (HeldSignals' tests are the trainer's)."""

import os
import signal
import time

import pytest

from bsn.training.signals import stop_on_sigterm


def test_only_the_first_sigterm_interrupts_so_the_second_cannot_cut_the_stop_short():
    """`timeout` signals the command and then its process group: two SIGTERMs, one after the other."""
    before = signal.getsignal(signal.SIGTERM)
    with stop_on_sigterm():
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.1)  # the handler runs here, inside the raises block
        try:  # while the stop's checkpoint is being written: ignored
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.1)
        except KeyboardInterrupt:
            pytest.fail("a second SIGTERM interrupted the stop")
    assert signal.getsignal(signal.SIGTERM) is before


def test_a_sigterm_whose_keyboard_interrupt_is_swallowed_still_asks_the_run_to_stop():
    """Library code with a bare `except:` can eat the KeyboardInterrupt (a study run once trained on
    after its SIGTERM); the trainer's `should_stop` reads what the handler recorded."""
    calls = []
    with stop_on_sigterm(on_first=lambda: calls.append("first"), on_exit=lambda: calls.append("exit")) as received:
        assert not received
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.1)
        except KeyboardInterrupt:  # swallowed, as a bare except would
            pass
        assert received == [signal.SIGTERM] and calls == ["first"]
    assert calls == ["first", "exit"]
