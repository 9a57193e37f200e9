"""The car: CARLA's steering and torque curves on highway-env's kinematic bicycle, a powertrain, a grip limit.

Everything here works on numpy arrays (one value per car) or on floats, with the
same operations in the same order either way, so a batch of cars and a single
highway-env ``Vehicle`` compute the same doubles.

Facts from the paper's CARLA vehicle: mass 2090 kg, wheel
radius 0.367 m, front wheels at most 70 deg; steering curve (speed km/h ->
fraction of the maximum) (0, 1), (20, 0.9 alpha), (60, 0.8 alpha), (120, 0.7 alpha);
torque curve (rpm -> Nm) (0, 400), (890, 500.76 beta), (5729.577, 400).

Design of the rebuild (CARLA's powertrain and tyres are not published):

- Powertrain: one fixed gear, chosen so the torque curve's last point (5729.577
  rpm = 600 rad/s) is reached at highway-env's top speed of 40 m/s, so engine
  speed = GEAR x wheel speed. Drive acceleration = throttle x torque(rpm) x GEAR /
  (wheel radius x mass), minus rolling resistance (0.015 g) and air drag
  (0.5 rho Cd A v^2 / m with a Model 3's Cd 0.23 and 2.22 m^2) and, off throttle,
  engine braking (0.06 v (1 - throttle) m/s^2, about 1.8 m/s^2 when coasting at
  30 m/s), never taking the speed below zero (no brake, no reverse). Without the
  engine braking the car could only slow down by air drag, and a throttle of 0.1
  would still settle at 32 m/s; with it, throttle 0.1 / 0.3 / 0.5 settle near
  3 / 19 / 37 m/s. Full throttle from rest reaches 100 km/h in 8.9 s at nominal
  beta (11.9 s at beta 0.65, 7.1 s at 1.35; a test bounds the nominal in 8-12 s).
- Grip: the kinematic bicycle turns on the path radius (L/2) / sin(slip) at any
  speed. The rebuild limits the lateral acceleration v^2 sin(slip) / (L/2) to
  ``grip`` g (default 1.0, dry asphalt): a car asking for more gets a slip angle
  whose lateral acceleration is ``slide`` x grip x g (default 1.0: the limit
  itself; below 1, sliding friction under the static peak), so it runs wide.
  ``grip=None`` switches the limit off and the motion is exactly highway-env's
  ``Vehicle.step``.
"""

from __future__ import annotations

import math

import numpy as np

from envs.parameters import ParameterSpec

DT = 1.0 / 30.0  # s, CARLA's synchronous tick = highway-env's simulation and policy step
MASS = 2090.0  # kg
WHEEL_RADIUS = 0.367  # m
MAX_STEER = math.radians(70.0)  # front wheels at full lock
LENGTH = 5.0  # m, highway-env's Vehicle.LENGTH (the bicycle's wheelbase)
MAX_SPEED = 40.0  # m/s, highway-env's Vehicle.MAX_SPEED
G = 9.81
STEER_SPEEDS = np.array([0.0, 20.0, 60.0, 120.0])  # km/h
STEER_FRACTIONS = np.array([0.9, 0.8, 0.7])  # nominal steer1..3 (x alpha)
TORQUE_RPM = np.array([0.0, 890.0, 5729.577])
TORQUE1 = 500.76  # Nm at 890 rpm (x beta); 400 Nm at 0 and at 5729.577 rpm
GEAR = (5729.577 * 2 * math.pi / 60) * WHEEL_RADIUS / MAX_SPEED  # engine rad/s per wheel rad/s (5.505)
ROLLING = 0.015 * G  # m/s^2
DRAG = 0.5 * 1.225 * 0.23 * 2.22 / MASS  # 1/m, times v^2
ENGINE_BRAKE = 0.06  # 1/s, times v and (1 - throttle): the drivetrain's drag off throttle
GRIP = 1.0  # default peak lateral acceleration, in g
SLIDE = 1.0  # sliding friction as a fraction of the peak (1: a plain cap at the peak)

PARAMETERS = {
    "alpha": ParameterSpec(
        1.0,
        (0.3, 1.4),
        "scales the speed-dependent steering curve (steer1..3); above 1.4 the wheel angle at 20 km/h would pass 88 deg",
    ),
    "beta": ParameterSpec(1.0, (0.3, 2.0), "scales the torque curve's middle point (500.76 Nm at 890 rpm)"),
}


def steer_fraction(speed, alpha):
    """Fraction of the maximum wheel angle at ``speed`` [m/s] (CARLA's curve, constant beyond 120 km/h)."""
    kmh = np.abs(speed) * 3.6
    f1, f2, f3 = 0.9 * alpha, 0.8 * alpha, 0.7 * alpha
    return np.where(
        kmh < 20.0,
        1.0 + (f1 - 1.0) * kmh / 20.0,
        np.where(
            kmh < 60.0,
            f1 + (f2 - f1) * (kmh - 20.0) / 40.0,
            np.where(kmh < 120.0, f2 + (f3 - f2) * (kmh - 60.0) / 60.0, f3),
        ),
    )


def torque(rpm, beta):
    """Engine torque [Nm] at ``rpm`` (CARLA's curve, constant beyond its last point)."""
    t1 = TORQUE1 * beta
    return np.where(
        rpm < 890.0,
        400.0 + (t1 - 400.0) * rpm / 890.0,
        np.where(rpm < 5729.577, t1 + (400.0 - t1) * (rpm - 890.0) / (5729.577 - 890.0), 400.0),
    )


def controls(steer, throttle, speed, alpha, beta):
    """Commands -> (front wheel angle [rad], acceleration [m/s^2]) for highway-env's ``Vehicle.act``."""
    wheel = steer * MAX_STEER * steer_fraction(speed, alpha)
    rpm = np.abs(speed) / WHEEL_RADIUS * GEAR * (60.0 / (2.0 * math.pi))
    drive = throttle * torque(rpm, beta) * GEAR / (WHEEL_RADIUS * MASS)
    accel = drive - ROLLING - DRAG * speed * speed - ENGINE_BRAKE * (1.0 - throttle) * speed
    return wheel, np.maximum(accel, -speed / DT)  # resistance stops the car, never reverses it


def slip(wheel, speed, grip=GRIP, slide=SLIDE):
    """The bicycle's slip angle, with the grip limit (``grip=None``: highway-env's arctan(tan(delta) / 2))."""
    return _grip_limited(np.arctan(1 / 2 * np.tan(wheel)), speed, grip, slide)


def _grip_limited(beta, speed, grip, slide):
    """The free slip angle ``beta`` held to the grip limit (unchanged with ``grip=None``)."""
    if grip is None:
        return beta
    v2 = speed * speed
    lateral = v2 * np.abs(np.sin(beta)) / (LENGTH / 2)
    held = np.minimum(slide * grip * G * (LENGTH / 2) / np.maximum(v2, 1e-12), 1.0)
    return np.where(lateral > grip * G, np.sign(beta) * np.arcsin(held), beta)


def kinematic_step(x, y, heading, speed, wheel, accel, grip=GRIP, slide=SLIDE):
    """One highway-env ``Vehicle.step(DT)`` for arrays of cars (its speed clip, its update order).

    Returns new (x, y, heading, speed) and whether each car's tyres were sliding.
    """
    accel = np.where(
        speed > MAX_SPEED,
        np.minimum(accel, 1.0 * (MAX_SPEED - speed)),
        np.where(speed < -MAX_SPEED, np.maximum(accel, 1.0 * (-MAX_SPEED - speed)), accel),
    )
    free = np.arctan(1 / 2 * np.tan(wheel))
    beta = _grip_limited(free, speed, grip, slide)
    x = x + speed * np.cos(heading + beta) * DT
    y = y + speed * np.sin(heading + beta) * DT
    heading = heading + speed * np.sin(beta) / (LENGTH / 2) * DT
    speed = speed + accel * DT
    return x, y, heading, speed, beta != free
