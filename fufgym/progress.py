"""Progress of long commands on stderr: a tqdm bar on a terminal, plain lines in a log.

A bar redrawn with carriage returns is unreadable in a log file, and tqdm's automatic mode
(disable=None) shows nothing at all when stderr is not a terminal, so a logged `fufgym evaluate`
could sit silent for minutes. `Progress` draws the bar on a terminal and otherwise prints one
line when it starts, then at most every `every` seconds (and at the end), e.g.

    evaluate: 12/36 episodes (33 %), 1 min 35 s elapsed, about 3 min 10 s left

Waiting loops that complete no unit for a while call `poll()` so the lines keep coming.
"""

from __future__ import annotations

import sys
import time

LOG_INTERVAL = 30.0  # [s] between progress lines when stderr is not a terminal


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {seconds} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes} min"


class Progress:
    """Counts units of work (episodes, cases, steps) towards `total`.

    Args:
        total: units expected; desc: the label ("evaluate"); unit: singular unit name.
        every: seconds between lines when not on a terminal (0: a line per update; default
            LOG_INTERVAL).
        enabled: False shows nothing (messages passed to `write` are still printed).
        initial: units already done (a resumed run).
        stream: where to write (default sys.stderr, looked up at construction).
    """

    def __init__(self, total: float, desc: str, unit: str, every: float | None = None, enabled: bool = True, initial: float = 0, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.total, self.desc, self.unit = total, desc, unit
        self.every = LOG_INTERVAL if every is None else every
        self.n = initial
        self.postfix = ""
        self.enabled = enabled
        self.start = time.perf_counter()
        self._initial = initial
        self._last_line = -float("inf")
        self.bar = None
        isatty = getattr(self.stream, "isatty", None)
        self.terminal = bool(isatty and isatty())
        if enabled and self.terminal:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, desc=desc, unit=unit, file=self.stream, dynamic_ncols=True)
        elif enabled:
            self._line(f"{self.desc}: started, {self._count()}")

    def _count(self) -> str:
        units = self.unit if self.total == 1 else f"{self.unit}s"
        share = f" ({100.0 * self.n / self.total:.0f} %)" if self.total else ""
        return f"{self.n:g}/{self.total:g} {units}{share}"

    def _line(self, text: str) -> None:
        print(text, file=self.stream, flush=True)
        self._last_line = time.perf_counter()

    def _status(self) -> str:
        elapsed = time.perf_counter() - self.start
        text = f"{self.desc}: {self._count()}, {_duration(elapsed)} elapsed"
        done = self.n - self._initial
        if 0 < done and self.n < self.total:
            text += f", about {_duration(elapsed / done * (self.total - self.n))} left"
        return text + (f", {self.postfix}" if self.postfix else "")

    def update(self, n: float = 1) -> None:
        self.n += n
        if self.bar is not None:
            self.bar.update(n)
        else:
            self.poll(force=self.every <= 0)

    def set_postfix(self, text: str) -> None:
        """A short status shown after the count (the bar's postfix, or the next line's tail)."""
        self.postfix = text
        if self.bar is not None:
            self.bar.set_postfix_str(text)

    def poll(self, force: bool = False) -> None:
        """Print a line if `every` seconds have passed since the last one (log mode only)."""
        if self.enabled and self.bar is None and (force or time.perf_counter() - self._last_line >= self.every):
            self._line(self._status())

    def write(self, message: str) -> None:
        """A message that does not break the bar."""
        if self.bar is not None:
            self.bar.write(message, file=self.stream)
        else:
            print(message, file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            self._line(f"{self.desc}: finished, {self._count()} in {_duration(time.perf_counter() - self.start)}")
        self.enabled = False
