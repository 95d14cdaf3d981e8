"""Failed sign-ins per client address, in a moving window (``limits``): a guess-many-usernames guard that
complements the per-account lockout (``backend.auth.service.authenticate``). Kept in memory: one backend
process serves the clinic, and a restart forgetting the window only gives a guesser a fresh allowance."""

from __future__ import annotations

import math
import time

from limits import parse
from limits.storage import MemoryStorage
from limits.strategies import MovingWindowRateLimiter


class LoginThrottle:
    """``blocked(address)`` → seconds to wait (0: go ahead); ``failed(address)`` counts one failure.

    ``limit`` is a ``limits`` rate string, e.g. ``"20 per 5 minutes"``.
    """

    def __init__(self, limit: str) -> None:
        self.limit = parse(limit)
        self._window = MovingWindowRateLimiter(MemoryStorage())

    def blocked(self, address: str) -> int:
        if self._window.test(self.limit, address):
            return 0
        reset_at = self._window.get_window_stats(self.limit, address).reset_time
        return max(1, math.ceil(reset_at - time.time()))

    def failed(self, address: str) -> None:
        self._window.hit(self.limit, address)
