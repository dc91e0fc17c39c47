"""The FIT activity of a served session in episodes: on the session's clock, the distance
added up, one lap per episode, the timer stopped between them; read back with fitdecode."""

import itertools
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest

from test_store.test_fit_activity import read_back
from velosim.store.fit_recorder import ActivityRecorder

COLUMNS = ["time", "x", "speed", "distance", "altitude", "pedal_torque", "episode",
           "session_time"]
START = datetime(2026, 12, 15, 2, 27, 0, 300_000, tzinfo=UTC)


def session_blocks():
    """Three episodes logged at 200 Hz: 30.2 s riding, 5 s fallen (nothing logged), 12.1 s,
    a reset at once, 20.4 s; each starts at time and distance 0."""
    blocks, t_session = [], 0.0
    lengths, gaps = (30.2, 12.1, 20.4), (5.0, 0.0, 0.0)
    for ep, (length, gap) in enumerate(zip(lengths, gaps, strict=True), start=1):
        t = np.arange(1, round(length * 200) + 1) / 200.0
        speed = 6.0 + 0.1 * ep + 0.0 * t
        rows = np.column_stack([t, 0 * t, speed, speed * t, 0.05 * speed * t, 0 * t + 20.0,
                                0 * t + ep, t_session + t])
        for k in range(0, len(rows), 50):  # 4 blocks a second, as the engine sends them
            blocks.append(rows[k:k + 50])
        t_session += length + gap
    return blocks, lengths, gaps


def test_episodes_make_laps_on_the_sessions_clock(tmp_path):
    blocks, lengths, gaps = session_blocks()
    rec = ActivityRecorder(COLUMNS)
    for b in blocks:
        rec.add_block(b)
    routes = []

    def position(d):
        routes.append(np.array(d))
        return 46.0 + d / 111_000.0, 7.0 + 0 * d

    path = rec.write(tmp_path / "s.fit", 0.34, 2.5, position, altitude_offset=500.0, start=START)
    frames, records, laps, sessions = read_back(path)
    ts = [r["timestamp"] for r in records]
    dist = np.array([r["distance"] for r in records])
    assert all(b > a for a, b in itertools.pairwise(ts))   # time never goes back
    assert np.all(np.diff(dist) >= 0)                                 # nor does the distance
    # the first record is the first logged step, 5 ms after the session's start (FIT: whole
    # seconds), the last the session's last step
    end_s = sum(lengths) + sum(gaps)
    assert abs((ts[0] - START).total_seconds() - 0.005) <= 1.0
    assert abs((ts[-1] - START).total_seconds() - end_s) <= 1.0
    ridden = sum((6.0 + 0.1 * ep) * length for ep, length in enumerate(lengths, start=1))
    assert dist[-1] == pytest.approx(ridden, abs=0.1)
    # one lap per episode, each starting at its episode's start on the session's clock: to
    # the FIT's whole second, and a second later after a reset at once (records are a second
    # apart, and the episode before ended with its last step)
    assert len(laps) == 3 and sessions[0]["num_laps"] == 3
    starts = [0.005, lengths[0] + gaps[0] + 0.005, lengths[0] + gaps[0] + lengths[1] + 0.005]
    for lap, s0, length, ep in zip(laps, starts, lengths, (1, 2, 3), strict=True):
        late = (lap["start_time"] - START).total_seconds() - s0
        assert -0.5 <= late <= (0.5 if ep < 3 else 1.5), (ep, late)
        assert lap["total_distance"] == pytest.approx((6.0 + 0.1 * ep) * length, abs=7.0)
        assert lap["total_timer_time"] == pytest.approx(length, abs=1.0)
        assert abs(lap["total_ascent"] - 0.05 * (6.0 + 0.1 * ep) * length) <= 1.0
    assert sum(lap["total_distance"] for lap in laps) == pytest.approx(dist[-1], abs=0.05)
    s = sessions[0]
    assert s["total_elapsed_time"] == pytest.approx(end_s - 0.005, abs=1e-3)
    # the fallen 5 s and the steps between episodes are not timer time
    assert s["total_timer_time"] == pytest.approx(sum(lap["total_timer_time"] for lap in laps),
                                                  abs=1e-3)
    # the climb of each episode, not the way back to the start at each reset
    assert s["total_ascent"] == sum(lap["total_ascent"] for lap in laps)
    assert frames["event"] == 2 + 2 * 2  # timer start, stop and start at each restart, stop
    # positions from the distance along the route: back near the route's start at each
    # episode (its first record: at most a second into it)
    route_d = routes[0]
    lat = np.array([r["position_lat"] * 180 / 2**31 for r in records])
    assert lat == pytest.approx(46.0 + route_d / 111_000.0, abs=1e-6)
    for i in (0, *rec.episode_starts):
        assert route_d[i] <= 6.3
    # within an episode the rider moves on along the route; each episode's last step is kept
    bounds = [0, *rec.episode_starts, len(records)]
    for k, (a, b) in enumerate(itertools.pairwise(bounds)):
        assert np.all(np.diff(route_d[a:b]) > 0)
        assert route_d[b - 1] == pytest.approx((6.0 + 0.1 * (k + 1)) * lengths[k])
    # a record a second at most, never two in one second
    gaps_s = np.round(np.diff([(t - START).total_seconds() for t in ts]), 6)
    assert np.all(gaps_s >= 1.0) and np.all(gaps_s <= 6.0), gaps_s


def test_a_log_without_episodes_runs_on_its_own_time(tmp_path):
    rec = ActivityRecorder(["time", "speed", "distance"])
    t = np.arange(1, 2001) / 200.0
    rec.add_block(np.column_stack([t, 0 * t + 5.0, 5.0 * t]))
    path = rec.write(tmp_path / "a.fit", 0.34, 2.5, start=START - timedelta(seconds=1))
    _, records, laps, _ = read_back(path)
    # 0.005, 1.005, ..., 8.005 s and the last row, 10 s, in place of 9.005 s (a second apart)
    assert len(laps) == 1 and len(records) == 10 and records[-1]["distance"] == 50.0
