"""FIT activity files (Garmin's Flexible and Interoperable Data Transfer) of a ride.

:func:`write_fit_activity` writes, through ``fit-tool``, what Garmin Connect, Strava and
TrainingPeaks read as a cycling activity (FIT profile: Activity File): ``file_id`` (type
activity), a timer start ``event``, one ``record`` per sample (timestamp, distance, speed,
power, cadence, heart rate, altitude; latitude and longitude when the route is georeferenced),
a timer stop ``event``, one ``lap`` per lap (``lap_distance`` metres each, the last one shorter;
one lap by default; or one lap per episode of a served session, ``episode_starts``, with the
timer stopped between episodes), one ``session`` (sport cycling, sub-sport virtual activity,
totals, averages and maxima) and the ``activity`` message. The file is written atomically
(``velosim.store.atomic``): whole, or not at all.

:class:`velosim.store.fit_recorder.ActivityRecorder` keeps the records of a served session
(``velosim serve --fit``).
"""

from __future__ import annotations

import logging
import math
import sys
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from velosim.errors import DataFileError, ParameterError
from velosim.store.atomic import atomic_path

#: The FIT epoch, 1989-12-31T00:00:00Z, in Unix seconds.
FIT_EPOCH_S = 631065600
#: Arrays a ride hands over, with units; ``time`` and ``distance`` are required.
RECORD_FIELDS = {
    "time": "s from the start", "distance": "m", "speed": "m/s", "power": "W",
    "cadence": "1/min", "heart_rate": "1/min", "altitude": "m", "lat": "deg", "lon": "deg",
}


def _import_fit_tool() -> None:
    """Import fit-tool without the change it makes to logging.

    ``fit_tool.utils.logging`` calls ``logging.basicConfig()`` when it is imported, giving the
    root logger a handler: after the first FIT file, every velosim record (which propagates to
    the root) was printed twice, once as ``velosim: ...`` and once as ``2026-12-15 02:27:12,479
    ...`` (``velosim serve --fit``). A library does not configure the root logger, so what
    the import added to it is taken off again.
    """
    if "fit_tool.utils.logging" in sys.modules:
        return
    root = logging.getLogger()
    before = list(root.handlers)
    import fit_tool.utils.logging  # noqa: F401  (the module that calls basicConfig)

    for handler in [h for h in root.handlers if h not in before]:
        root.removeHandler(handler)


def _array(records: Mapping[str, object], name: str, n: int | None) -> np.ndarray | None:
    if name not in records or records[name] is None:
        return None
    a = np.asarray(records[name], dtype=float).ravel()
    if n is not None and len(a) != n:
        raise ParameterError(name, f"{len(a)} values", f"{n} values, one per record")
    return a


def _mean(a: np.ndarray | None) -> float | None:
    if a is None:
        return None
    ok = a[np.isfinite(a)]
    return float(ok.mean()) if ok.size else None


def _max(a: np.ndarray | None) -> float | None:
    if a is None:
        return None
    ok = a[np.isfinite(a)]
    return float(ok.max()) if ok.size else None


def _summary(msg, r: dict[str, np.ndarray | None], sl: slice, t0_ms: int,
             breaks: np.ndarray) -> None:
    """Fill a lap or session message with the totals of the records in ``sl``; ``breaks``
    (one flag per record) marks the records the ride started again at (a new episode): the
    time and the climb from the record before are in the elapsed time only."""
    t = r["time"][sl]
    joined = ~breaks[sl][1:]  # the steps between records ridden through
    msg.start_time = t0_ms + round(t[0] * 1000)
    msg.timestamp = t0_ms + round(t[-1] * 1000)
    msg.total_elapsed_time = float(t[-1] - t[0])
    msg.total_timer_time = float(np.diff(t)[joined].sum())
    d = r["distance"][sl]
    msg.total_distance = float(d[-1] - d[0])
    for name, fit_avg, fit_max, rounding in (
            ("speed", "avg_speed", "max_speed", float), ("power", "avg_power", "max_power", round),
            ("heart_rate", "avg_heart_rate", "max_heart_rate", round),
            ("cadence", "avg_cadence", "max_cadence", round)):
        a = r[name]
        if a is None:
            continue
        avg, mx = _mean(a[sl]), _max(a[sl])
        if avg is not None:
            setattr(msg, fit_avg, rounding(avg))
            setattr(msg, fit_max, rounding(mx))
    alt = r["altitude"]
    if alt is not None:
        rises = np.diff(alt[sl])[joined]  # not the way back to the start at a reset
        msg.total_ascent = round(float(rises[rises > 0].sum()))
        msg.total_descent = round(float(-rises[rises < 0].sum()))


def write_fit_activity(path: str | Path, records: Mapping[str, object],
                       start: datetime | None = None, lap_distance: float | None = None,
                       product: str = "velosim",
                       episode_starts: Sequence[int] | None = None) -> Path:
    """Write the FIT activity of :func:`build_fit_activity` to ``path`` atomically."""
    fit = build_fit_activity(records, start, lap_distance, product, episode_starts)
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fit.to_file(str(tmp))
    except OSError as exc:  # includes a parent that is not a directory
        raise DataFileError(path, f"cannot write the FIT activity ({exc.strerror or exc})"
                            ) from None
    return path


def build_fit_activity(records: Mapping[str, object], start: datetime | None = None,
                       lap_distance: float | None = None, product: str = "velosim",
                       episode_starts: Sequence[int] | None = None):
    """The FIT activity of a ride, as a ``fit_tool.FitFile``.

    Parameters
    ----------
    records : mapping
        Arrays of equal length, one value per record (:data:`RECORD_FIELDS`, SI units but
        cadence and heart rate per minute); ``time`` strictly increasing from the first
        record; a NaN leaves that field out of that record.
    start : datetime, optional
        Wall-clock time of ``time == 0`` (default now, UTC; a served session passes its
        start).
    lap_distance : float, optional
        Start a new lap every so many metres (default one lap).
    episode_starts : sequence of int, optional
        Records at which the ride started again (a reset or a fall ended the episode before):
        each starts a lap, and the timer is stopped from the record before to it (timer
        events): that interval is in the elapsed time and the distance, not in the timer time
        or the climb.
    """
    _import_fit_tool()
    from fit_tool.fit_file_builder import FitFileBuilder
    from fit_tool.profile.messages.activity_message import ActivityMessage
    from fit_tool.profile.messages.event_message import EventMessage
    from fit_tool.profile.messages.file_id_message import FileIdMessage
    from fit_tool.profile.messages.lap_message import LapMessage
    from fit_tool.profile.messages.record_message import RecordMessage
    from fit_tool.profile.messages.session_message import SessionMessage
    from fit_tool.profile.profile_type import (
        Activity,
        Event,
        EventType,
        FileType,
        LapTrigger,
        Manufacturer,
        SessionTrigger,
        Sport,
        SubSport,
    )

    unknown = set(records) - set(RECORD_FIELDS)
    if unknown:
        raise ParameterError(sorted(unknown)[0], "a record array",
                             f"one of {', '.join(RECORD_FIELDS)}")
    t = _array(records, "time", None)
    if t is None or _array(records, "distance", None) is None:
        raise ParameterError("records", sorted(records), "at least 'time' and 'distance'")
    n = len(t)
    r = {name: _array(records, name, n) for name in RECORD_FIELDS}
    if n < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ParameterError("time", "the record times", "finite, strictly increasing seconds")
    if not np.all(np.isfinite(r["distance"])):
        raise ParameterError("distance", "the record distances", "finite metres")
    if lap_distance is not None and not (math.isfinite(lap_distance) and lap_distance > 0):
        raise ParameterError("lap_distance", lap_distance, "a positive number of metres")
    restarts = sorted({int(i) for i in episode_starts or ()} - {0})
    if restarts and not 0 < restarts[0] <= restarts[-1] < n:
        raise ParameterError("episode_starts", restarts, f"record indices in 1..{n - 1}")
    breaks = np.zeros(n, dtype=bool)
    breaks[restarts] = True
    start = start or datetime.now(UTC)
    if start.tzinfo is None:
        start = start.replace(tzinfo=UTC)
    t0_ms = round(start.timestamp() * 1000)
    t_end_ms = t0_ms + round(t[-1] * 1000)

    builder = FitFileBuilder(auto_define=True, min_string_size=50)
    fid = FileIdMessage()
    fid.type = FileType.ACTIVITY
    fid.manufacturer = Manufacturer.DEVELOPMENT.value
    fid.product = 1
    fid.time_created = t0_ms
    fid.serial_number = 0x56534D31
    fid.product_name = product
    builder.add(fid)
    ev = EventMessage()
    ev.event, ev.event_type, ev.timestamp = Event.TIMER, EventType.START, t0_ms
    builder.add(ev)

    def timer(event_type, t_ms: int) -> None:
        ev = EventMessage()
        ev.event, ev.event_type, ev.timestamp = Event.TIMER, event_type, t_ms
        builder.add(ev)

    for i in range(n):
        if breaks[i]:  # the ride stopped at the record before and starts again here
            timer(EventType.STOP_ALL, t0_ms + round(t[i - 1] * 1000))
            timer(EventType.START, t0_ms + round(t[i] * 1000))
        rec = RecordMessage()
        rec.timestamp = t0_ms + round(t[i] * 1000)
        rec.distance = float(r["distance"][i])
        for name, attr, conv in (("speed", "speed", float), ("power", "power", round),
                                 ("cadence", "cadence", round),
                                 ("heart_rate", "heart_rate", round),
                                 ("altitude", "altitude", float),
                                 ("lat", "position_lat", float), ("lon", "position_long", float)):
            a = r[name]
            if a is not None and math.isfinite(a[i]):
                setattr(rec, attr, conv(a[i]))
        builder.add(rec)

    timer(EventType.STOP_ALL, t_end_ms)

    d = r["distance"]
    starts = {0, *restarts}
    if lap_distance is not None:
        marks = np.searchsorted(d - d[0], np.arange(lap_distance, d[-1] - d[0], lap_distance))
        starts |= {int(m) for m in marks if 0 < m < n - 1}
    starts = sorted(starts)
    laps = list(zip(starts, [*starts[1:], n], strict=True))
    for k, (a, b) in enumerate(laps):
        lap = LapMessage()
        lap.message_index = k
        lap.event, lap.event_type = Event.LAP, EventType.STOP
        lap.lap_trigger = LapTrigger.SESSION_END if k == len(laps) - 1 else \
            LapTrigger.MANUAL if b in restarts else LapTrigger.DISTANCE
        lap.sport, lap.sub_sport = Sport.CYCLING, SubSport.VIRTUAL_ACTIVITY
        # a lap ends where the next begins (its last record is the next lap's first; across
        # a restart that step is in the distance, not in the timer time or the climb)
        _summary(lap, r, slice(a, min(b + 1, n)), t0_ms, breaks)
        builder.add(lap)

    ses = SessionMessage()
    ses.message_index = 0
    ses.event, ses.event_type = Event.SESSION, EventType.STOP
    ses.trigger = SessionTrigger.ACTIVITY_END
    ses.sport, ses.sub_sport = Sport.CYCLING, SubSport.VIRTUAL_ACTIVITY
    ses.first_lap_index, ses.num_laps = 0, len(laps)
    _summary(ses, r, slice(0, n), t0_ms, breaks)
    builder.add(ses)

    act = ActivityMessage()
    act.timestamp = t_end_ms
    act.total_timer_time = ses.total_timer_time
    act.num_sessions = 1
    act.type = Activity.MANUAL
    act.event, act.event_type = Event.ACTIVITY, EventType.STOP
    # local_date_time: seconds since the FIT epoch 1989-12-31T00:00 in local time (the
    # offset from the timestamp tells readers the rider's time zone)
    offset = start.astimezone().utcoffset()
    act.local_timestamp = round(t_end_ms / 1000) - FIT_EPOCH_S + \
        round(offset.total_seconds() if offset else 0)
    builder.add(act)

    return builder.build()


def records_from_outputs(columns: Mapping[str, np.ndarray], wheel_radius: float,
                         gear_ratio: float, rate_hz: float | None = 1.0, position=None,
                         measured: Mapping[str, np.ndarray] | None = None,
                         altitude_offset: float = 0.0) -> dict[str, np.ndarray]:
    """FIT records (:data:`RECORD_FIELDS`) from a ride's named outputs, ``rate_hz`` per second
    and one at the last row (None: one per row).

    ``columns`` holds at least ``time``, ``distance``, ``speed`` (docs/model.md); ``altitude``
    and ``pedal_torque`` where present. The virtual rider's crank power is the crank torque
    times the crank rate, P = T_c omega_c with omega_c = v / (r_R G), and the cadence is that
    crank rate in 1/min (velosim's fixed gear G). ``measured`` (arrays on the same rows, e.g.
    a trainer's ``power``, ``cadence``, ``heart_rate``) replaces what it names. ``position``
    maps route distance to (latitude, longitude) arrays for a georeferenced route, and
    ``altitude_offset`` (its start's elevation, m) turns the model's altitude above the start
    into an elevation.
    """
    t = np.asarray(columns["time"], dtype=float)
    if t.size == 0:
        raise ParameterError("ride", "no rows", "a ride with outputs to write")
    if rate_hz is None:
        picks = np.arange(t.size)
    else:
        # the first row at or after each whole period (within a microsecond of it), and the
        # last row: the activity's totals are those at its end
        marks = np.arange(t[0], t[-1] + 1e-9, 1.0 / float(rate_hz)) - 1e-6
        picks = np.unique(np.append(np.clip(np.searchsorted(t, marks), 0, t.size - 1),
                                    t.size - 1))
    rec: dict[str, np.ndarray] = {"time": t[picks] - t[0]}
    speed = np.asarray(columns["speed"], dtype=float)[picks]
    rec["distance"] = np.asarray(columns["distance"], dtype=float)[picks]
    rec["speed"] = np.abs(speed)
    if "altitude" in columns:
        rec["altitude"] = np.asarray(columns["altitude"], dtype=float)[picks] + altitude_offset
    if "pedal_torque" in columns:
        omega_crank = np.abs(speed) / (wheel_radius * gear_ratio)
        rec["power"] = np.maximum(np.asarray(columns["pedal_torque"], dtype=float)[picks], 0.0) \
            * omega_crank
        rec["cadence"] = omega_crank * 60.0 / (2.0 * math.pi)
    for name, values in (measured or {}).items():
        rec[name] = np.asarray(values, dtype=float)[picks]
    if position is not None:
        rec["lat"], rec["lon"] = position(rec["distance"])
    return rec
