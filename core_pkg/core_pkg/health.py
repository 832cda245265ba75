"""Node health without rclpy: what every node reports on `/diagnostics` once a second.

The pieces are shared by the simulator, the planner, the NMPC and the recorder; each node's own
policy (its thresholds) lives beside it (``sim/sim_health.py``, ``planner_health.py``,
``nmpc_health.py``) and the node only converts a `Report` to diagnostic_msgs
(``ros_io/diagnostics_msg.py``).

- `RateMeter`: the rate of a topic from its message stamps [Hz] (in lockstep: per simulated
  second, whatever the wall speed; a repeated stamp -- a re-announced step -- is not a new
  message) and the age of the last message on the receiver's clock [s].
- `CountRates`: rates from running counts sampled at report time (the recorder).
- `PercentileWindow`: nearest-rank percentiles of the last `size` values.
- `Threshold`: a named limit with a WARN and an ERROR level.
- `Health`: a node's inputs (with the age after which each is stale) and outputs, turned into
  one `Report` with the worst level of everything checked.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Iterable, Optional

# diagnostic_msgs/DiagnosticStatus levels (a test checks they match the message)
OK, WARN, ERROR = 0, 1, 2
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR'}
PERIOD = 1.0          # s (wall) between two reports of a node
RATE_WINDOW = 2.0     # s of message stamps over which a rate is measured


class RateMeter:
    """Messages of one topic: count, rate over the last `window` seconds of stamps, age."""

    def __init__(self, window: float = RATE_WINDOW) -> None:
        self.window_ns = int(round(window * 1e9))
        self.count = 0                               # messages, repeats included
        self.last_received_ns: Optional[int] = None  # receiver's clock at the last message
        self._stamps: deque[int] = deque()

    def add(self, stamp_ns: int, received_ns: int) -> None:
        self.count += 1
        self.last_received_ns = received_ns
        if self._stamps and stamp_ns == self._stamps[-1]:
            return                                   # a repeated step
        if self._stamps and stamp_ns < self._stamps[-1]:
            self._stamps.clear()                     # the source's clock restarted
        self._stamps.append(stamp_ns)
        while self._stamps[0] < stamp_ns - self.window_ns:
            self._stamps.popleft()

    def rate(self) -> float:
        """(distinct stamps - 1) / their span [Hz]; 0 with fewer than two."""
        if len(self._stamps) < 2:
            return 0.0
        return (len(self._stamps) - 1) * 1e9 / (self._stamps[-1] - self._stamps[0])

    def age(self, now_ns: int) -> Optional[float]:
        """Seconds since the last message on the receiver's clock; None before the first."""
        if self.last_received_ns is None:
            return None
        return max(0, now_ns - self.last_received_ns) * 1e-9


class CountRates:
    """Rates from running counts sampled at report time [1/s of the caller's clock]: for a
    node that counts messages anyway (the recorder) and must not time each one."""

    def __init__(self) -> None:
        self._last: Optional[tuple[int, dict[str, int]]] = None

    def update(self, now_ns: int, counts: dict[str, int]) -> dict[str, float]:
        """Per key: (count - count at the previous update) / elapsed; 0 at the first update."""
        last, self._last = self._last, (now_ns, dict(counts))
        if last is None or now_ns <= last[0]:
            return {k: 0.0 for k in counts}
        seconds = (now_ns - last[0]) * 1e-9
        return {k: (n - last[1].get(k, 0)) / seconds for k, n in counts.items()}


class PercentileWindow:
    """The last `size` values (e.g. solve times [ms]) and their nearest-rank percentiles."""

    def __init__(self, size: int = 200) -> None:
        self._values: deque[float] = deque(maxlen=size)

    def __len__(self) -> int:
        return len(self._values)

    def add(self, value: float) -> None:
        self._values.append(float(value))

    def percentile(self, p: float) -> float:
        """The smallest value with at least p % of the window at or below it; NaN when empty."""
        if not self._values:
            return math.nan
        ordered = sorted(self._values)
        return ordered[max(0, math.ceil(p / 100.0 * len(ordered)) - 1)]


@dataclass(frozen=True)
class Threshold:
    """WARN when the value is beyond `warn`, ERROR beyond `error` (None: no ERROR level);
    beyond = above, or below with below=True; exactly at a limit is still the better level."""

    name: str
    warn: float
    error: Optional[float] = None
    unit: str = ''
    below: bool = False

    def level(self, value: float) -> int:
        sign = -1.0 if self.below else 1.0
        if self.error is not None and sign * value > sign * self.error:
            return ERROR
        return WARN if sign * value > sign * self.warn else OK

    def check(self, value: float) -> tuple[int, str]:
        """(level, text) of `value`; the text says which limit it passed."""
        level = self.level(value)
        if level == OK:
            return OK, ''
        limit = self.error if level == ERROR else self.warn
        side = '<' if self.below else '>'
        unit = f' {self.unit}' if self.unit else ''
        return level, f'{self.name} {value:.3g}{unit} {side} {limit:g}{unit}'


@dataclass(frozen=True)
class Input:
    """stale_after: seconds without a message after which the input is stale (None: never,
    e.g. a latched map); required: WARN until the first message arrives."""

    stale_after: Optional[float] = None
    required: bool = True


@dataclass
class Report:
    """One DiagnosticStatus: the worst level, the texts of what is not OK, key/value pairs."""

    name: str
    hardware_id: str
    level: int = OK
    message: str = 'OK'
    values: list[tuple[str, str]] = field(default_factory=list)


def _num(value: float) -> str:
    return 'nan' if math.isnan(value) else f'{value:.4g}'


def _text(value: object) -> str:
    """A value as diagnostics show it: strings as they are, bools lower case, ints in full."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    return _num(float(value))


class Health:
    """The inputs and outputs of one node and its report (keys: `<topic>.rate_hz`,
    `<topic>.age_s` (inputs), `<topic>.count`; then the node's own values)."""

    def __init__(self, name: str, hardware_id: str, inputs: dict[str, Input],
                 outputs: Iterable[str] = ()) -> None:
        self.name, self.hardware_id = name, hardware_id
        self.inputs = dict(inputs)
        self.meters = {t: RateMeter() for t in [*self.inputs, *outputs]}

    def heard(self, topic: str, stamp_ns: int, now_ns: int) -> None:
        """A message received on (or published to) `topic`."""
        self.meters[topic].add(stamp_ns, now_ns)

    def report(self, now_ns: int, checks: Iterable[tuple[int, str]] = (),
               values: Iterable[tuple[str, object]] = ()) -> Report:
        """`checks`: the node's (level, text) findings (text '' when OK); `values`: its own
        key/value pairs. Inputs: WARN when required and never heard, or stale."""
        found = [c for c in checks if c[0] != OK]
        pairs: list[tuple[str, str]] = []
        for topic, meter in self.meters.items():
            pairs.append((f'{topic}.rate_hz', _num(meter.rate())))
            spec = self.inputs.get(topic)
            if spec is not None:
                age = meter.age(now_ns)
                pairs.append((f'{topic}.age_s', 'never' if age is None else _num(age)))
                if age is None:
                    if spec.required:
                        found.append((WARN, f'no {topic} yet'))
                elif spec.stale_after is not None and age > spec.stale_after:
                    found.append((WARN, f'{topic} stale: {age:.1f} s > {spec.stale_after:g} s'))
            pairs.append((f'{topic}.count', str(meter.count)))
        pairs += [(k, _text(v)) for k, v in values]
        level = max((lvl for lvl, _ in found), default=OK)
        message = '; '.join(text for lvl, text in sorted(found, key=lambda c: -c[0])) or 'OK'
        return Report(self.name, self.hardware_id, level, message, pairs)
