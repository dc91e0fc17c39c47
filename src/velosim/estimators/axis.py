"""The torque estimator and motor command of one rig axis (paper eqs 28-29), as Numba kernels.

A rig axis is a rotating part that the rider drives and a motor loads: the rear wheel on its
roller (pedal torque, paper Sec. 4.2) or the handlebar (steer torque; the paper's nomenclature
lists ε_h and M_hm for it). Its dynamics are paper eq 28,

    I ε = M_rider − M_motor − b ω,                                                  (eq 28)

so the rider's torque follows from the measured angular acceleration and the known motor torque
(eq 29): M_rider = I ε + M_motor + b ω. The bearing loss b ω is not in the paper's eq 28; it is
kept here (b may be 0) because a rig's roller loss is known from a coast-down and would
otherwise bias the estimate by b ω. Here ε comes from the encoder angle through the third-order
state-variable filter of :mod:`velosim.estimators.filters`, and the motor torque (the torque the
rig reports as applied, i.e. that of the previous sample) is passed through *the same* filter, so
that both terms carry the same delay and the estimate is exactly the filtered rider torque,
LP[M_rider] = I LP[ε] + LP[M_motor] + b LP[ω]. (Using the unfiltered motor torque as eq 29
literally reads would add the difference of two delays, a transient error every time the motor
torque changes.)

The motor command inverts eq 28 for the acceleration that the virtual bicycle prescribes, with a
rate (and for the handlebar an angle) tracking term that removes drift between rig and model:

    ε_target = ε_v − k_ω (ω_rig − ω_v) − k_θ (θ_rig − θ_v)
    M_motor  = clip(M_rider − b ω_rig − I ε_target, ±M_max).

With M_rider known the rig's axis then accelerates as the virtual one does, so the rider feels
the virtual bicycle's inertia and resistances (eq 18) instead of the rig's own.

Packing (flat float64 arrays, one formulation used by the Python classes and the compiled ride
loop):

- estimator state ``z`` (8): angle filter [θ̂, ω̂, ε̂, θ_prev], motor-torque filter
  [M̂, dM̂, d²M̂, M_prev]
- axis parameters ``p`` (5): ``[I, k_ω, k_θ, M_max, b]`` (see :func:`pack_axis`)
- filter coefficients ``coef`` (15): :func:`velosim.estimators.filters.filter_coefficients`
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from velosim.errors import ParameterError
from velosim.estimators.filters import (
    filter_coefficients,
    filter_reset,
    filter_reset_moving,
    filter_step,
)

#: Length of an axis estimator state.
N_AXIS_STATES = 8
#: Length of a packed axis parameter array.
N_AXIS_PARAMS = 5
#: Names of the packed axis parameters, in order.
AXIS_PARAMS = ("inertia", "rate_gain", "angle_gain", "torque_limit", "damping")


def pack_axis(inertia: float, rate_gain: float, angle_gain: float,
              torque_limit: float, damping: float = 0.0) -> np.ndarray:
    """Pack one axis: inertia (kg m²), k_ω (1/s), k_θ (1/s²), M_max (N m), b (N m s/rad)."""
    values = (inertia, rate_gain, angle_gain, torque_limit, damping)
    for name, value in zip(AXIS_PARAMS, values, strict=True):
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ParameterError(name, value, "a finite number")
    if inertia <= 0:
        raise ParameterError("inertia", inertia, "a positive inertia in kg m^2")
    for name, value in (("rate_gain", rate_gain), ("angle_gain", angle_gain),
                        ("damping", damping)):
        if value < 0:
            raise ParameterError(name, value, "a non-negative number")
    if torque_limit <= 0:
        raise ParameterError("torque_limit", torque_limit, "a positive torque in N m")
    return np.array(values, dtype=np.float64)


# Called at every step of the ride loop: compiled without reference counting (_nrt=False)
# and without exception paths (error_model="numpy"); see velosim.model.kernels.
@njit(cache=True, error_model="numpy", _nrt=False)
def axis_reset(z, angle, motor_torque):
    """Put an axis estimator at rest: angle constant, motor torque constant."""
    filter_reset(z[0:4], angle)
    filter_reset(z[4:8], motor_torque)


@njit(cache=True, error_model="numpy", _nrt=False)
def axis_reset_moving(z, angle, rate, motor_torque, lag):
    """Put an axis estimator on an axis turning steadily at ``rate`` (filter lag ``lag``)."""
    filter_reset_moving(z[0:4], angle, rate, lag)
    filter_reset(z[4:8], motor_torque)


@njit(cache=True, error_model="numpy", _nrt=False)
def axis_torque_estimate(z, angle, motor_torque_applied, coef, p):
    """One sample of the rider-torque estimator, paper eq 29: M_rider = I ε + M_motor (+ b ω).

    Parameters
    ----------
    z : float64[8]
        Estimator state, updated in place.
    angle : float
        Encoder angle of the axis at this sample, rad.
    motor_torque_applied : float
        Motor torque the rig applied over the last interval (the previous step's), N m.
    coef : float64[15]
        Filter coefficients.
    p : float64[5]
        Axis parameters from :func:`pack_axis`.

    Returns
    -------
    float
        Estimated rider torque on the axis (filtered), N m.
    """
    filter_step(z[0:4], angle, coef)
    filter_step(z[4:8], motor_torque_applied, coef)
    return p[0] * z[2] + z[4] + p[4] * z[1]


@njit(cache=True, error_model="numpy", _nrt=False)
def axis_motor_command(rider_torque, target_accel, target_rate, target_angle,
                       rig_rate, rig_angle, p):
    """Motor torque that makes the rig's axis move as the virtual one (eq 28 inverted).

    Returns ``clip(M_rider − b ω_rig − I (ε_v − k_ω (ω_rig − ω_v) − k_θ (θ_rig − θ_v)),
    ±M_max)``.
    """
    accel = (target_accel - p[1] * (rig_rate - target_rate)
             - p[2] * (rig_angle - target_angle))
    cmd = rider_torque - p[4] * rig_rate - p[0] * accel
    if cmd > p[3]:
        cmd = p[3]
    elif cmd < -p[3]:
        cmd = -p[3]
    return cmd


class AxisEstimator:
    """One rig axis: the torque estimate of eq 29 and the motor command of eq 28 inverted.

    The shared state of :class:`~velosim.estimators.pedal.PedalTorqueEstimator` and
    :class:`~velosim.estimators.steer.SteerTorqueEstimator`: the third-order differentiating
    filters of the encoder angle and the applied motor torque (``z``), their coefficients, the
    filter's delay ``lag`` (3 / ω_c) and the packed axis parameters ``p`` (:func:`pack_axis`).
    """

    def __init__(self, inertia: float, dt: float, bandwidth_hz: float, rate_gain: float,
                 angle_gain: float, torque_limit: float, damping: float):
        self.dt = dt
        self.coef = filter_coefficients(bandwidth_hz, dt)
        self.lag = 3.0 / (2.0 * math.pi * float(bandwidth_hz))
        self.p = pack_axis(float(inertia), float(rate_gain), float(angle_gain),
                           float(torque_limit), float(damping))
        self.z = np.zeros(N_AXIS_STATES)
        # both reset kernels compiled (or loaded from Numba's cache) now, not at the first
        # reset of a moving axis: in a real-time engine that is the first rig packet, which
        # would stall the loop for as long as the compile takes (seconds with a cold cache)
        axis_reset_moving(np.zeros(N_AXIS_STATES), 0.0, 1.0, 0.0, self.lag)
        axis_reset(np.zeros(N_AXIS_STATES), 0.0, 0.0)

    def _reset(self, angle: float, motor_torque: float, rate: float) -> None:
        if rate == 0.0:
            axis_reset(self.z, float(angle), float(motor_torque))
        else:
            axis_reset_moving(self.z, float(angle), float(rate), float(motor_torque), self.lag)

    def _estimate(self, angle: float, motor_torque_applied: float) -> float:
        return float(axis_torque_estimate(self.z, float(angle), float(motor_torque_applied),
                                          self.coef, self.p))
