"""The speed along a path: the arc length s(t), ṡ, s̈ of a move over ``length`` in ``duration``.

``cosine`` (Hwang's Fig. 4 is missing; the circle's design assumes it): ṡ rises from rest to the
cruise speed V over ``ramp`` as V·(1 − cos(πt/ramp))/2, cruises, and falls symmetrically;
V = length/(duration − ramp). Speed and acceleration are continuous, the jerk bounded.
``trapezoid``: constant acceleration V/ramp up and down, V = length/(duration − ramp); the
acceleration steps at the ramps' ends. ``minimum-jerk``: s = L(10τ³ − 15τ⁴ + 6τ⁵), τ = t/duration
(Flash & Hogan 1985), no cruise: its peak speed is 1.875·L/duration and ``ramp`` does not apply.
After ``duration`` the path is at rest at its end.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PROFILES", "speed_profile", "duration_for_speed", "cruise_speed"]

PROFILES = ("cosine", "trapezoid", "minimum-jerk")
#: peak speed × duration / length of the minimum-jerk profile
MJ_PEAK = 1.875


def cruise_speed(profile: str, length: float, duration: float, ramp: float) -> float:
    """The top speed of the profile (m/s)."""
    if profile == "minimum-jerk":
        return MJ_PEAK * length / duration
    return length / (duration - ramp)


def duration_for_speed(profile: str, length: float, speed: float, ramp: float) -> float:
    """The duration a cruise ``speed`` gives (the inverse of :func:`cruise_speed`)."""
    if profile == "minimum-jerk":
        return MJ_PEAK * length / speed
    return length / speed + ramp


def duration_for_ramp_share(profile: str, length: float, speed: float, share: float) -> float:
    """The duration T whose top speed is ``speed`` when the ramps last ``share``·T."""
    if profile == "minimum-jerk":
        return MJ_PEAK * length / speed
    return length / (speed * (1 - share))


def speed_profile(t, length: float, duration: float, ramp: float, profile: str = "cosine"):
    """s(t), ṡ, s̈ at the times ``t`` (arrays)."""
    t = np.asarray(t, dtype=float)
    s, v, a = (np.zeros_like(t) for _ in range(3))
    done = t >= duration
    s[done] = length
    if profile == "minimum-jerk":
        m = ~done & (t > 0)
        x = t[m] / duration
        s[m] = length * x**3 * (10 - 15 * x + 6 * x**2)
        v[m] = length / duration * 30 * x**2 * (1 - x) ** 2
        a[m] = length / duration**2 * 60 * x * (1 - x) * (1 - 2 * x)
        return s, v, a
    V = length / (duration - ramp)
    up = t < ramp
    down = (t > duration - ramp) & ~done
    mid = ~(up | down | done)
    u = duration - t[down]  # time left: the mirror image of the ramp up
    if profile == "cosine":
        w = np.pi / ramp
        s[up] = 0.5 * V * (t[up] - np.sin(w * t[up]) / w)
        v[up] = 0.5 * V * (1 - np.cos(w * t[up]))
        a[up] = 0.5 * V * w * np.sin(w * t[up])
        s[down] = length - 0.5 * V * (u - np.sin(w * u) / w)
        v[down] = 0.5 * V * (1 - np.cos(w * u))
        a[down] = -0.5 * V * w * np.sin(w * u)
    elif profile == "trapezoid":
        acc = V / ramp
        s[up] = 0.5 * acc * t[up] ** 2
        v[up] = acc * t[up]
        a[up] = acc
        s[down] = length - 0.5 * acc * u**2
        v[down] = acc * u
        a[down] = -acc
    else:
        raise ValueError(f"unknown speed profile {profile!r}: one of {', '.join(PROFILES)}")
    s[mid] = 0.5 * V * ramp + V * (t[mid] - ramp)
    v[mid] = V
    return s, v, a
