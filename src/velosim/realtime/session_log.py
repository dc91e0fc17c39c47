"""Session logs: a CSV (or MCAP) file of every logged step and a JSON sidecar.

The CSV has one header line of column names (model outputs as in ``velosim.model.outputs``,
then the platform pose, leg lengths, saturated motor commands, rig inputs (empty when the
rig was not in use), direct rider commands, the output flags, the ``episode`` and the
``session_time``) and one row per logged step, so spreadsheet tools, pandas
(``pd.read_csv``) and PlotJuggler open it directly. Units, settings, the episodes and the
final statistics are in ``LOG.meta.json``. ``--log-format mcap`` writes the same rows as an
MCAP file (``velosim.realtime.session_mcap``) for Foxglove and PlotJuggler.

**Episodes.** A fall, a reset or the safe state ends an episode and the next ride starts the
next: the ``episode`` column numbers them from 1, ``time`` is each episode's own simulated
time (step count × step: 0.005, 0.01, ... exactly), ``session_time`` the time since the
session's first step (it never goes back), and the sidecar lists every episode (rows, end
time, how it ended). A fallen bicycle is not logged: its episode's last row is the fall.

**Digits.** Each value is written with the digits its unit is resolved to by the sensors and
the model (:data:`DECIMALS`: 1 µm, 1 µrad, 10 µm/s, 0.1 mm/s², 1 mN m), not the 17 of a
float64, which would triple the file for noise.

The engine hands rows over four times a second; the writer flushes each block to the
operating system at once and ``fsync``s at least every second, so a crash of either process
loses at most the last second. A log is a stream, so it is not written atomically like
velosim's other files; the sidecar is.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import time
from pathlib import Path

import numpy as np

from velosim.errors import DataFileError
from velosim.store.atomic import atomic_write_text


def default_log_path(directory: str | os.PathLike[str] = ".", suffix: str = ".csv") -> Path:
    """``velosim-session-YYYYmmdd-HHMMSS.csv`` (or ``suffix``) in ``directory``."""
    return Path(directory) / time.strftime(f"velosim-session-%Y%m%d-%H%M%S{suffix}")


def meta_path(log_path: str | os.PathLike[str]) -> Path:
    """The JSON sidecar beside a log."""
    p = Path(log_path)
    return p.with_name(p.name + ".meta.json")


def check_log_path(path: str | os.PathLike[str]) -> Path:
    """``path`` if a session log can be written there (in a directory that exists).

    Called before the engine starts, so that a log that cannot be written is a one-line error
    at once; nothing is left behind by the check (no directory is created: a typo in a path
    is an error, not a new directory tree).

    Raises
    ------
    DataFileError
        If the directory does not exist or the file cannot be opened for writing.
    """
    p = Path(path)
    existed = p.exists()
    if not p.parent.is_dir():
        what = "is not a directory" if p.parent.exists() else "does not exist"
        raise DataFileError(str(p), f"cannot write: the session log's directory {p.parent} "
                            f"{what}")
    try:
        with open(p, "a", encoding="utf-8"):
            pass
    except OSError as exc:
        raise DataFileError(str(p), f"cannot write the session log ({exc.strerror})") from None
    if not existed:
        p.unlink()
    return p


#: Decimals each unit is written with: what the sensors and the model resolve. 1 µs of time
#: (the shortest step is 50 µs); 1 µm (the vibration submodel's heaves are millimetres, a
#: road profile's resolution 0.1 mm); 1 µrad (encoders resolve 1e-3 to 1e-4 rad); 10 µm/s and
#: 10 µrad/s; 0.1 mm/s² (ISO 2631-1's lowest comfort band starts at 0.315 m/s²); 1 mN m; 0.01 N.
DECIMALS: dict[str, int] = {"s": 6, "m": 6, "rad": 6, "m/s": 5, "rad/s": 5, "m/s^2": 4,
                            "rad/s^2": 4, "N m": 3, "N": 2, "1": 4, "": 6}


def decimals(units: dict[str, str], columns: list[str]) -> list[int]:
    """Decimals of each column (:data:`DECIMALS` by its unit; 6 for an unknown unit)."""
    return [DECIMALS.get(units.get(c, ""), 6) for c in columns]


def fixed(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals, trailing zeros dropped ("" for NaN)."""
    if value != value:
        return ""
    if not -1e15 < value < 1e15:  # (no model value is this large; written exactly if one is)
        return repr(value)
    text = f"{value:.{digits}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text == "-0" else text


class EpisodeBook:
    """The episodes of a session as its rows arrive (``episode`` column) and end."""

    def __init__(self, columns: list[str]):
        self._col = columns.index("episode") if "episode" in columns else None
        self.episodes: list[dict] = []
        self._open: dict | None = None

    def count(self, block: np.ndarray, first_row: int) -> None:
        """Count a block's rows into their episodes (a new number opens the next)."""
        if self._col is None or not len(block):
            return
        numbers = block[:, self._col]
        starts = np.flatnonzero(np.r_[True, numbers[1:] != numbers[:-1]])
        ends = np.r_[starts[1:], len(numbers)]
        for a, b in zip(starts, ends, strict=True):
            n = int(numbers[a])
            if self._open is None or self._open["episode"] != n:
                self._open = {"episode": n, "first_row": first_row + int(a), "rows": 0}
                self.episodes.append(self._open)
            self._open["rows"] += int(b - a)

    def end(self, info: dict) -> None:
        """An episode ended (the engine's ``episode`` message: number, how, time)."""
        for ep in reversed(self.episodes):
            if ep["episode"] == info.get("episode"):
                ep.update({k: info[k] for k in ("ended", "time", "session_time") if k in info})
                return
        self.episodes.append({"episode": info.get("episode"), "first_row": None, "rows": 0,
                              **{k: info[k] for k in ("ended", "time", "session_time")
                                 if k in info}})


class LogWriter:
    """What every session log does: the sidecar, the episodes, the rows' digits, syncing.

    Parameters
    ----------
    path : path
        The log to create.
    columns : list of str
    units : dict
        Column -> unit (written to the sidecar; they also set each column's digits).
    meta : dict
        Anything else worth keeping (rate, scenario, configuration).
    fsync_every_s : float
        Longest time between ``fsync`` calls.
    """

    format = "csv"

    def __init__(self, path, columns: list[str], units: dict[str, str], meta: dict,
                 fsync_every_s: float = 1.0):
        self.path = Path(path)
        self.columns = list(columns)
        self.units = {c: units.get(c, "") for c in self.columns}
        self.decimals = decimals(self.units, self.columns)
        self.rows = 0
        self.fsync_every_s = fsync_every_s
        self._last_sync = time.monotonic()
        self.book = EpisodeBook(self.columns)
        self.meta = {"format": "velosim-session-log", "version": 2, "file_format": self.format,
                     "columns": self.columns, "units": self.units,
                     "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **meta}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._open()
        except OSError as exc:
            raise DataFileError(str(self.path), f"cannot write ({exc.strerror})") from None
        self._write_sidecar()

    # -- what each format writes ------------------------------------------------------------
    def _open(self) -> None:
        raise NotImplementedError

    def _write_rows(self, block: np.ndarray) -> None:
        raise NotImplementedError

    def _sync(self) -> None:
        raise NotImplementedError

    def _close_file(self) -> None:
        raise NotImplementedError

    def event(self, payload: dict) -> None:
        """An event of the session (the MCAP log records them; the CSV's sidecar does not)."""

    # -- common -----------------------------------------------------------------------------
    def _write_sidecar(self) -> None:
        self.meta["episodes"] = self.book.episodes
        atomic_write_text(meta_path(self.path), json.dumps(self.meta, indent=2, default=str))

    def write_block(self, block: np.ndarray) -> None:
        """Append rows (n, len(columns)) and flush them."""
        self._write_rows(block)
        self.book.count(block, self.rows)
        self.rows += len(block)
        now = time.monotonic()
        if now - self._last_sync >= self.fsync_every_s:
            self._sync()
            self._last_sync = now

    def end_episode(self, info: dict) -> None:
        """An episode ended: recorded in the sidecar at once (atomically)."""
        self.book.end(info)
        self._write_sidecar()

    def close(self, summary: dict | None = None) -> None:
        """Flush, sync and close; record ``summary`` in the sidecar."""
        if self._closed():
            return
        self._close_file()
        if summary is not None:
            self.meta["summary"] = summary
        self.meta["rows"] = self.rows
        self._write_sidecar()

    def _closed(self) -> bool:
        raise NotImplementedError


class SessionLog(LogWriter):
    """CSV session log (:class:`LogWriter`)."""

    format = "csv"

    def _open(self) -> None:
        self._fh = open(self.path, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._fh)
        self._writer.writerow(self.columns)
        self._fh.flush()

    def _write_rows(self, block: np.ndarray) -> None:
        digits = self.decimals
        self._writer.writerows([fixed(v, d) for v, d in zip(row, digits, strict=True)]
                               for row in block.tolist())
        self._fh.flush()

    def _sync(self) -> None:
        os.fsync(self._fh.fileno())

    def _close_file(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()

    def _closed(self) -> bool:
        return self._fh.closed


def open_session_log(path, log_format: str, columns: list[str], units: dict[str, str],
                     meta: dict) -> LogWriter:
    """A session log of ``log_format`` ("csv" or "mcap") at ``path``."""
    if log_format == "mcap":
        from velosim.realtime.session_mcap import McapSessionLog

        return McapSessionLog(path, columns, units, meta)
    return SessionLog(path, columns, units, meta)


#: A number as the writer writes it (``repr`` of a float, ``str`` of an integer): ASCII
#: decimal only, so "inf", "nan", "1_000" or other scripts' digits are not numbers here.
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?\Z", re.ASCII)
#: Columns that must be present in every row (no empty value).
_REQUIRED = ("time",)
_FLAG_MAX = 2**32 - 1


def _short(value: object, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _parse_row(path: Path, columns: list[str], row: list[str], lineno: int) -> list[float]:
    values = []
    for name, text in zip(columns, row, strict=True):
        if text == "":
            if name in _REQUIRED or name == "flags":
                raise DataFileError(str(path), f"{name} is empty: expected a number", lineno)
            values.append(math.nan)  # the writer's empty: a value not in use (rig_* columns)
            continue
        v = float(text) if _NUMBER.match(text) else math.nan
        if not math.isfinite(v):
            raise DataFileError(str(path), f"{name} = {_short(text)}: expected a finite "
                                "decimal number", lineno)
        if name == "flags" and not (v == int(v) and 0 <= v <= _FLAG_MAX):
            raise DataFileError(str(path), f"flags = {_short(text)}: expected an integer of "
                                f"flag bits from 0 to {_FLAG_MAX}", lineno)
        values.append(v)
    return values


def _text_lines(fh, path: Path):
    """The file's lines as text, each decoded as UTF-8 (an error names its line)."""
    for lineno, raw in enumerate(fh, start=1):
        try:
            yield raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise DataFileError(str(path), f"not UTF-8 text (byte 0x{raw[exc.start]:02x}): "
                                "expected a velosim session log (CSV)", lineno) from None


def _check_header(path: Path, columns: list[str]) -> None:
    if "time" not in columns:
        raise DataFileError(str(path), "header has no 'time' column: not a velosim session "
                            "log", 1)
    seen = set()
    for name in columns:
        if not name or not name.isprintable() or len(name) > 100:
            raise DataFileError(str(path), f"column name {_short(name)}: expected a printable "
                                "name of at most 100 characters", 1)
        if name in seen:
            raise DataFileError(str(path), f"column {name!r} appears twice", 1)
        seen.add(name)


def read_meta(path: str | os.PathLike[str]) -> dict:
    """The sidecar of a log ({} if there is none), its fields checked (one-line errors)."""
    mp = meta_path(path)
    if not mp.exists():
        return {}
    try:
        meta = json.loads(mp.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise DataFileError(str(mp), f"not a readable JSON sidecar ({type(exc).__name__}: "
                            f"{_short(str(exc))})") from None
    if not isinstance(meta, dict):
        raise DataFileError(str(mp), f"the sidecar is {type(meta).__name__}: expected a JSON "
                            "object")
    checks = {
        "surfaces": (lambda v: isinstance(v, dict) and all(
            isinstance(k, str) and k.lstrip("-").isdigit() and len(k) < 10
            and isinstance(n, str) for k, n in v.items()),
            "an object of surface id (an integer) -> name"),
        "units": (lambda v: isinstance(v, dict) and all(isinstance(u, str) for u in v.values()),
                  "an object of column -> unit"),
        "columns": (lambda v: isinstance(v, list) and all(isinstance(c, str) for c in v),
                    "a list of column names"),
        "rate_hz": (lambda v: not isinstance(v, bool) and isinstance(v, (int, float))
                    and math.isfinite(v) and 0 < v <= 1e6, "a rate in Hz, 0 to 1e6"),
        "log_rate_hz": (lambda v: not isinstance(v, bool) and isinstance(v, (int, float))
                        and math.isfinite(v) and 0 < v <= 1e6, "a rate in Hz, 0 to 1e6"),
    }
    for name, (ok, expected) in checks.items():
        if name in meta and not ok(meta[name]):
            raise DataFileError(str(mp), f"{name} = {_short(meta[name])}: expected {expected}")
    return meta


def read_log(path: str | os.PathLike[str]) -> tuple[list[str], np.ndarray, dict]:
    """Read a session log: (columns, data (n, m), meta (the sidecar, or {} if absent)).

    Every value is checked: a finite ASCII decimal number (empty where the writer left a value
    out), ``flags`` an integer of flag bits; the sidecar's fields have their types.

    Raises
    ------
    DataFileError
        If the file is missing, is not UTF-8 CSV, has no header, or a row or the sidecar is
        not what the writer writes (one line: file, line, field, value, expected).
    """
    p = Path(path)
    try:
        fh = open(p, "rb")
    except OSError as exc:
        raise DataFileError(str(p), f"cannot read ({exc.strerror})") from None
    with fh:
        reader = csv.reader(_text_lines(fh, p))
        try:
            try:
                columns = next(reader)
            except StopIteration:
                raise DataFileError(str(p), "empty file: expected a header of column names",
                                    1) from None
            _check_header(p, columns)
            rows = []
            for row in reader:
                lineno = reader.line_num
                if not row:
                    continue
                if len(row) != len(columns):
                    # a crash can cut the last line short: accept that, nothing else
                    if lineno > 2 and next(reader, None) is None:
                        break
                    raise DataFileError(str(p), f"{len(row)} fields, expected {len(columns)}",
                                        lineno)
                rows.append(_parse_row(p, columns, row, lineno))
        except csv.Error as exc:
            raise DataFileError(str(p), f"not a CSV session log ({exc})",
                                reader.line_num) from None
    meta = read_meta(p)
    data = np.array(rows, dtype=float).reshape(len(rows), len(columns))
    return columns, data, meta
