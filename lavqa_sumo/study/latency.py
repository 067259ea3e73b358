"""The sweep's latency distribution, table ``[sweep.latency]``: what it says, its file of delays, and the
trial's :class:`~lavqa_sumo.decision.latency.LatencyModel` it becomes (``docs/sweeps.md``, "Latency as a
distribution").

``kind = "fixed"`` (the paper, the default): every question waits the grid's ``latency_ms``.
``kind = "lognormal"``: each grid value is the median, ``sigma`` the spread of ``log tau``.
``kind = "empirical"``: the delays of a CSV file's ``delay_ms`` column, resampled as they are; the grid
is one point, the file's median.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path

from lavqa_sumo.core.config import FieldError, check
from lavqa_sumo.decision.latency import LATENCY_KINDS, LatencyModel

__all__ = ["LatencySpec", "DelayFile", "read_delay_file", "MAX_SIGMA", "MAX_DELAY_MS", "DELAY_COLUMN"]

MAX_SIGMA = 2.0
"""The largest lognormal ``sigma`` accepted (a 95% range of the delay of e^(+-3.9), about 50x either way)."""
MAX_DELAY_MS = 60_000.0
"""A measured delay above this [ms] is refused (the sweep's bound on ``latency_ms``)."""
QUANTILE_RANGE = (0.01, 0.99)
"""``lavqa_quantile`` must lie in this closed range."""
DELAY_COLUMN = "delay_ms"
"""The column of a delay file read (the console's ``delays.csv`` has it; other columns are ignored)."""


@dataclass(frozen=True, eq=False)
class DelayFile:
    """The delays of one file, as read: ``values_ms`` in file order, its sha256."""

    path: str
    sha256: str
    values_ms: tuple[float, ...]

    @property
    def median_ms(self) -> float:
        """The median delay [ms] (of an even count, the mean of the middle two)."""
        return float(statistics.median(self.values_ms))


def _problem(path: str, where: str, problem: str) -> FieldError:
    return FieldError("file", f"{path}: {where}{problem}")


def read_delay_file(path: str | Path) -> DelayFile:
    """Read the ``delay_ms`` column of a CSV file (other columns ignored) [ms].

    A missing file, an empty one, no ``delay_ms`` column, no rows, a value that is not a finite number,
    negative or above :data:`MAX_DELAY_MS` raises a ``FieldError`` for key ``file`` whose text names the
    file and the line (the sweep's loaders turn it into one line naming the sweep file and key too).
    """
    p = Path(path)
    name = str(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise _problem(name, "", "file not found") from None
    except IsADirectoryError:
        raise _problem(name, "", "is a directory, not a CSV file") from None
    except OSError as exc:
        raise _problem(name, "", f"cannot read: {exc.strerror}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _problem(name, "", f"not UTF-8 text: byte {data[exc.start]:#04x} at offset {exc.start}") from None
    reader = csv.reader(io.StringIO(text))
    header = None
    for header in reader:
        if any(c.strip() for c in header):
            break
    else:
        raise _problem(name, "", f"empty file (expected a header line with a {DELAY_COLUMN} column)")
    columns = [c.strip() for c in header]
    if DELAY_COLUMN not in columns:
        raise _problem(name, f"line {reader.line_num}: ", f"no {DELAY_COLUMN} column (columns: {', '.join(columns)})")
    col = columns.index(DELAY_COLUMN)
    values: list[float] = []
    for row in reader:
        if not any(c.strip() for c in row):
            continue  # blank lines
        line = f"line {reader.line_num}: {DELAY_COLUMN}: "
        if col >= len(row) or not row[col].strip():
            raise _problem(name, line, "missing value")
        raw = row[col].strip()
        try:
            v = float(raw)
        except ValueError:
            raise _problem(name, line, f"not a number: {raw!r}") from None
        if not math.isfinite(v):
            raise _problem(name, line, f"must be finite, got {raw}")
        if v < 0:
            raise _problem(name, line, f"must be >= 0 ms, got {raw}")
        if v > MAX_DELAY_MS:
            raise _problem(name, line, f"must be <= {MAX_DELAY_MS:g} ms, got {raw}")
        values.append(v)
    if not values:
        raise _problem(name, "", "no delays (a header line and no rows)")
    return DelayFile(name, hashlib.sha256(data).hexdigest(), tuple(values))


_MODELS: dict[tuple[str, str, float], LatencyModel] = {}
"""Per process: the empirical :class:`LatencyModel` of each (file, sha256, quantile), read once (a sweep's
tasks carry the file's name and digest, not its delays)."""


@dataclass(frozen=True)
class LatencySpec:
    """Table ``[sweep.latency]``: how each question's decision latency is drawn (defaults: the paper's
    fixed tau)."""

    kind: str = "fixed"
    """``"fixed"`` (every question waits ``latency_ms``), ``"lognormal"`` or ``"empirical"``."""
    median_ms: tuple[float, ...] = ()
    """The medians [ms] (a number or a list in TOML): another way of writing the sweep's ``latency_ms``
    grid, which it sets (giving both, different, is an error). Resolved into ``latency_ms`` by the
    :class:`~lavqa_sumo.study.sweep.SweepConfig` (and then empty). Not for ``empirical``."""
    sigma: float = 0.0
    """Lognormal: the standard deviation of ``log tau``, in (0, :data:`MAX_SIGMA`]."""
    file: str = ""
    """Empirical: a CSV file with a ``delay_ms`` column (relative to the sweep file)."""
    lavqa_quantile: float = 0.5
    """The quantile of the delay the LAVQA operator shifts its risk by: 0.5, the median, is the paper's
    nominal tau; a higher one (0.9) is a named variant. Only for a distribution."""

    file_sha256: str = field(default="", init=False)
    """Empirical: the file's sha256 (set from the file; in ``config.json`` and the resume fingerprint)."""
    file_delays: int = field(default=0, init=False)
    """Empirical: how many delays the file holds."""
    file_median_ms: float = field(default=0.0, init=False)
    """Empirical: the file's median delay [ms], the sweep's one latency."""

    def __post_init__(self):
        check(self.kind in LATENCY_KINDS, "kind", f"must be one of {', '.join(LATENCY_KINDS)}, got {self.kind!r}")
        lo, hi = QUANTILE_RANGE
        check(
            lo <= self.lavqa_quantile <= hi,
            "lavqa_quantile",
            f"must be in [{lo:g}, {hi:g}], got {self.lavqa_quantile:g}",
        )
        for v in self.median_ms:
            check(0 <= v <= MAX_DELAY_MS, "median_ms", f"must be in [0, {MAX_DELAY_MS:g}] ms, got {v:g}")
        check(len(set(self.median_ms)) == len(self.median_ms), "median_ms", "lists a median twice")
        if self.kind != "lognormal":
            check(self.sigma == 0.0, "sigma", f"is for kind lognormal only (kind is {self.kind})")
        if self.kind != "empirical":
            check(not self.file, "file", f"is for kind empirical only (kind is {self.kind})")
        if self.kind == "fixed":
            check(
                self.lavqa_quantile == 0.5,
                "lavqa_quantile",
                "a fixed latency has no distribution to take a quantile of (kind lognormal or empirical)",
            )
        if self.kind == "lognormal":
            check(
                0 < self.sigma <= MAX_SIGMA,
                "sigma",
                f"must be in (0, {MAX_SIGMA:g}] for kind lognormal, got {self.sigma:g}",
            )
            for v in self.median_ms:
                check(v > 0, "median_ms", f"a lognormal median must be > 0 ms, got {v:g}")
        if self.kind == "empirical":
            check(bool(self.file), "file", "is required for kind empirical (a CSV file with a delay_ms column)")
            check(not self.median_ms, "median_ms", "an empirical latency's median is its file's: do not give one")
            delays = read_delay_file(self.file)
            object.__setattr__(self, "file_sha256", delays.sha256)
            object.__setattr__(self, "file_delays", len(delays.values_ms))
            object.__setattr__(self, "file_median_ms", delays.median_ms)

    @property
    def drawn(self) -> bool:
        """Whether questions draw their delays (not ``fixed``)."""
        return self.kind != "fixed"

    def model(self, latency_ms: float) -> LatencyModel | None:
        """The trial's latency model at grid point ``latency_ms`` (the median) [ms]; None for ``fixed``
        (the trial's fixed tau, exactly as without a latency table). An empirical model is read once per
        process (by file and sha256; a file changed since the sweep began is an error)."""
        if self.kind == "fixed":
            return None
        if self.kind == "lognormal":
            return LatencyModel(
                "lognormal", median_s=float(latency_ms) / 1000.0, sigma=self.sigma, lavqa_quantile=self.lavqa_quantile
            )
        key = (self.file, self.file_sha256, self.lavqa_quantile)
        if key not in _MODELS:
            delays = read_delay_file(self.file)
            if delays.sha256 != self.file_sha256:
                raise RuntimeError(f"{self.file}: the delay file changed since the sweep began (sha256 differs)")
            _MODELS[key] = LatencyModel(
                "empirical", values_s=tuple(v / 1000.0 for v in delays.values_ms), lavqa_quantile=self.lavqa_quantile
            )
        return _MODELS[key]

    def describe(self) -> str:
        """One line, e.g. ``"lognormal, sigma 0.5, LAVQA shifts by the 0.9 quantile"``."""
        if self.kind == "fixed":
            return "fixed"
        what = (
            f"lognormal, sigma {self.sigma:g}"
            if self.kind == "lognormal"
            else (f"empirical, {self.file_delays} delays from {self.file} (median {self.file_median_ms:g} ms)")
        )
        return f"{what}, LAVQA shifts by the {self.lavqa_quantile:g} quantile"
