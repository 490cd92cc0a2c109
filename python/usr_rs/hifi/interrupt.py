"""Ctrl-C during a high-fidelity run: stop at the end of the current control period, where the
state is a checkpoint's, instead of in the middle of a step.

Inside :class:`StopRequest` the first SIGINT only sets :attr:`StopRequest.requested`; the run
checks it once per control period, writes its checkpoint and raises :class:`Interrupted` (a
``KeyboardInterrupt``, so every caller treats it as Ctrl-C). A second SIGINT raises
``KeyboardInterrupt`` at once (the last checkpoint written stays the one to resume from). Outside
the main thread, or when the program has its own SIGINT handler, nothing is changed.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType
from typing import Any


class Interrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C at the end of a control period (the message says where it is saved)."""


class StopRequest:
    """A context in which SIGINT requests a stop (:attr:`requested`) instead of raising."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            current = signal.getsignal(signal.SIGINT)
            if current is signal.default_int_handler:
                self._previous = current
                signal.signal(signal.SIGINT, self._handler)
                self._installed = True
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:  # fmt: skip
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)
            self._installed = False
