"""A log that keeps the last entries only, but counts them all.

The simulated controllers log what they receive, for the tests to read
(which commands came, in which order) and for latency measurements; a
``sim-serve`` or an application left running for days must not keep every
command it ever received (about 200 bytes each).  :class:`CommandLog` keeps
the newest ``maxlen`` entries; ``len()`` is the number of entries ever
appended, and indices are absolute (entry ``k`` is the ``k``-th appended),
so ``log[n_before:]`` after a step still gives that step's entries.  An
entry that has been dropped raises :class:`IndexError` saying so, never a
silently shorter answer.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator

#: entries a simulator keeps per log: at 10 commands a second, the last quarter of an hour
DEFAULT_ENTRIES = 10_000


class CommandLog:
    def __init__(self, maxlen: int = DEFAULT_ENTRIES):
        if maxlen < 1:
            raise ValueError(f"a command log keeps at least 1 entry, not {maxlen}")
        self._items: deque = deque(maxlen=maxlen)
        self._count = 0

    @property
    def maxlen(self) -> int:
        return self._items.maxlen

    @property
    def first_kept(self) -> int:
        """The absolute index of the oldest entry still held."""
        return self._count - len(self._items)

    def append(self, entry) -> None:
        self._items.append(entry)
        self._count += 1

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator:
        return iter(list(self._items))

    def __getitem__(self, index):
        if isinstance(index, slice):
            start, stop, step = index.indices(self._count)
            if step != 1:
                raise ValueError("a command log is sliced with step 1")
            return [self._kept(k) for k in range(start, max(start, stop))]
        k = index + self._count if index < 0 else index
        return self._kept(k)

    def _kept(self, k: int):
        if not 0 <= k < self._count:
            raise IndexError(f"command log index {k} out of range (0 to {self._count - 1})")
        if k < self.first_kept:
            raise IndexError(f"command log entry {k} was dropped: the log keeps the last {self.maxlen} "
                             f"(from entry {self.first_kept} on)")
        return self._items[k - self.first_kept]
