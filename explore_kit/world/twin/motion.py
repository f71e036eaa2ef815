"""The twin's motion: pybullet's diffbot as a planar rigid body driven by wheel friction.

What pybullet does with the kit's robot (explore_kit/world/sim.py, assets/diffbot.urdf),
measured from its trajectories (scripts/identify_twin.py):

* The wheel motors (VELOCITY_CONTROL, 20 N m) hold the commanded wheel speed from the first
  of the six 1/60 s substeps of a control period: the wheels never lag, the body does.
* The body lags because the wheels slip: the friction force at each wheel's ground contact
  (lateralFriction 1.0, about 2/3 of the weight on the two wheels, the caster frictionless) is
  bounded, so a change of action takes several substeps to reach the new body velocity
  (friction-saturated, not a linear lag). A pivot turns about the stopped wheel only once
  the slip has died out.
* The reported pose (World.pose) is the base's centre of mass, 0.06 m behind the axle.
* Identified (world.IDENTIFIED_MOTION): the bound is low, 1.2 m/s² per unit mass driving
  and 1.4 m/s² braking (pybullet's per-substep accelerations when slipping sit there, with
  a spread of about 0.75 m/s² from substep to substep), so a change of action takes most of
  a control period to settle: the velocities are state.

The twin steps, per substep of dt = control_period / substeps: the body velocity (world
frame, at the base's centre of mass) and yaw rate receive the friction impulses of the two
wheel contacts, each the impulse that would cancel that contact's slip, bounded in
magnitude (a projected Gauss-Seidel over the two contacts, as Bullet's sequential impulse
solver does), then the pose moves with the new velocity (semi-implicit Euler, as Bullet).

What it leaves out: pitch and roll (the body rocks on its wheels and caster; its period-2
chatter in the substeps is what keeps one step's motion varying by a few mm between steps
that share their recent actions), the vertical motion (World.reset_robot puts the centre of
mass, not the wheels, at z = 0, so the robot first rises out of the floor over about ten
steps; the twin starts on the floor), load transfer onto the wheels when accelerating,
the wheels' own inertia, and every force of a wall: at a contact the twin reports the
collision and keeps moving, pybullet pushes the robot back (the episode ends there anyway).

How much those left-out parts weigh (identify.hidden_state_spread, results/twin_floor.json):
pybullet's next pose, retaken with the planar state kept and height, roll, pitch and their
rates drawn from other states, moves around its mean by a median 0.67 mm and 0.15 deg (95th
percentile 2.3 mm, 0.53 deg) under random actions, 0.32 mm and 0.04 deg under the reflex.
No planar twin can be expected below that, and the issue's one-step median of 0.1 deg lies
under it for random actions.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Parameter vector layout (float64): see IDENTIFIED for values.
P_RADIUS, P_TRACK, P_AXLE, P_MASS_PER_INERTIA, P_GRIP, P_DAMP, P_ITERS, P_GRIP_LAT, P_GRIP_BRAKE = range(9)
N_PARAMS = 9

STATE_X, STATE_Y, STATE_TH, STATE_VX, STATE_VY, STATE_OM, STATE_WL, STATE_WR = range(8)
N_STATE = 8
"""A robot's state: x [m], y [m], heading [rad] (the base's centre of mass, as World.pose),
vx, vy [m/s] (its velocity, world frame), yaw rate [rad/s], left and right wheel speeds
[rad/s]."""


@njit(cache=True)
def substep(s, wl_cmd, wr_cmd, par, dt):
    """Advance one robot's state `s` (float64 (8,), in place) by one physics substep `dt` [s]
    under the wheel speed commands (wl_cmd, wr_cmd) [rad/s]."""
    r = par[P_RADIUS]
    half = 0.5 * par[P_TRACK]
    d = par[P_AXLE]
    k = par[P_MASS_PER_INERTIA]
    limit = par[P_GRIP] * dt
    limit_lat = par[P_GRIP_LAT] * dt  # > 0: a box bound, along and across the wheel
    damp = 1.0 - par[P_DAMP] * dt
    iters = int(par[P_ITERS])
    th = s[STATE_TH]
    c = np.cos(th)
    sn = np.sin(th)
    # Body-frame velocity of the centre of mass, and yaw rate.
    u = (c * s[STATE_VX] + sn * s[STATE_VY]) * damp
    w = (-sn * s[STATE_VX] + c * s[STATE_VY]) * damp
    om = s[STATE_OM] * damp
    s[STATE_WL] = wl_cmd
    s[STATE_WR] = wr_cmd
    # Accumulated friction impulses per unit mass [m/s] at the two contacts (x ahead, y left).
    px0 = 0.0
    py0 = 0.0
    px1 = 0.0
    py1 = 0.0
    # Bullet's friction directions: the first along the contact's slip before the solve,
    # the second across it (P_GRIP_LAT < 0), each bounded on its own.
    e0x = 1.0
    e0y = 0.0
    e1x = 1.0
    e1y = 0.0
    if limit_lat < 0.0:
        for i in range(2):
            cy = half if i == 0 else -half
            sx = u - om * cy - r * (wl_cmd if i == 0 else wr_cmd)
            sy = w + om * d
            mag = np.sqrt(sx * sx + sy * sy)
            ex, ey = (sx / mag, sy / mag) if mag > 1e-6 else (1.0, 0.0)
            if i == 0:
                e0x, e0y = ex, ey
            else:
                e1x, e1y = ex, ey
    for _ in range(iters):
        for i in range(2):
            cy = half if i == 0 else -half
            rim = r * (wl_cmd if i == 0 else wr_cmd)
            # Contact point velocity minus the rim's: the slip.
            sx = u - om * cy - rim
            sy = w + om * d
            # Effective inverse mass (per unit mass) at the contact: I + k [-cy, d]^T [-cy, d].
            a11 = 1.0 + k * cy * cy
            a12 = -k * cy * d
            a22 = 1.0 + k * d * d
            det = a11 * a22 - a12 * a12
            dqx = -(a22 * sx - a12 * sy) / det
            dqy = -(-a12 * sx + a11 * sy) / det
            ox = px0 if i == 0 else px1
            oy = py0 if i == 0 else py1
            nx = ox + dqx
            ny = oy + dqy
            if limit_lat > 0.0:
                nx = min(max(nx, -limit), limit)
                ny = min(max(ny, -limit_lat), limit_lat)
            elif limit_lat < 0.0:
                ex = e0x if i == 0 else e1x
                ey = e0y if i == 0 else e1y
                n1 = min(max(nx * ex + ny * ey, -limit), limit)
                n2 = min(max(-nx * ey + ny * ex, -limit), limit)
                nx = n1 * ex - n2 * ey
                ny = n1 * ey + n2 * ex
            else:
                # Braking (an impulse backwards) loads the wheels more than driving forward.
                lim = limit if nx >= 0.0 else par[P_GRIP_BRAKE] * dt
                mag = np.sqrt(nx * nx + ny * ny)
                if mag > lim:
                    nx *= lim / mag
                    ny *= lim / mag
            dqx = nx - ox
            dqy = ny - oy
            if i == 0:
                px0 = nx
                py0 = ny
            else:
                px1 = nx
                py1 = ny
            u += dqx
            w += dqy
            om += k * (d * dqy + cy * dqx * -1.0)
    vx = c * u - sn * w
    vy = sn * u + c * w
    s[STATE_VX] = vx
    s[STATE_VY] = vy
    s[STATE_OM] = om
    s[STATE_X] += vx * dt
    s[STATE_Y] += vy * dt
    s[STATE_TH] = th + om * dt


@njit(cache=True)
def wrap(a):
    """An angle [rad] wrapped into [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@njit(cache=True)
def control_step(s, action, wheel_speed, par, dt, n_sub):
    """One control period: the action's wheel speeds (0 forward (v, v), 1 left (0, v),
    2 right (v, 0)) held for `n_sub` substeps of `dt` [s]; heading wrapped at the end."""
    wl = 0.0 if action == 1 else wheel_speed
    wr = 0.0 if action == 2 else wheel_speed
    for _ in range(n_sub):
        substep(s, wl, wr, par, dt)
    s[STATE_TH] = wrap(s[STATE_TH])


@njit(cache=True)
def step_many(states, actions, wheel_speed, par, dt, n_sub):
    """A copy of `states` (n, 8) after one control period each under `actions` (n,)."""
    out = states.copy()
    for i in range(states.shape[0]):
        control_step(out[i], actions[i], wheel_speed, par, dt, n_sub)
    return out
