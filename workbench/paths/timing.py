"""The speed along a path: the arc length s(t), ṡ, s̈ of a move over ``length`` in ``duration``.

``cosine`` (Hwang's Fig. 4 is missing; the circle's design assumes it): ṡ rises from rest to the
cruise speed V over ``ramp`` as V·(1 − cos(πt/ramp))/2, cruises, and falls symmetrically;
V = length/(duration − ramp). Speed and acceleration are continuous, the jerk bounded.
``trapezoid``: constant acceleration V/ramp up and down, V = length/(duration − ramp); the
acceleration steps at the ramps' ends. ``minimum-jerk``: s = L(10τ³ − 15τ⁴ + 6τ⁵), τ = t/duration
(Flash & Hogan 1985), no cruise: its peak speed is 1.875·L/duration and ``ramp`` does not apply.
After ``duration`` the path is at rest at its end.

Each profile is one object of :data:`SPEED_PROFILES`, by the name a ``[trajectory]`` table's
``profile`` gives (a new profile is one class and one entry there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PROFILES", "SPEED_PROFILES", "SpeedProfile", "speed_profile", "duration_for_speed", "cruise_speed",
           "duration_for_ramp_share"]  # fmt: skip

#: peak speed × duration / length of the minimum-jerk profile
MJ_PEAK = 1.875


@dataclass(frozen=True)
class SpeedProfile:
    """A speed profile with ramps: up from rest over ``ramp``, a cruise at V = length/(duration − ramp),
    down symmetrically (the subclasses give the ramp's shape)."""

    name: str
    #: whether the profile has ramps and a cruise (``ramp`` applies)
    ramps = True

    def cruise_speed(self, length: float, duration: float, ramp: float) -> float:
        """The top speed (m/s)."""
        return length / (duration - ramp)

    def duration_for_speed(self, length: float, speed: float, ramp: float) -> float:
        """The duration a top ``speed`` gives (the inverse of :meth:`cruise_speed`)."""
        return length / speed + ramp

    def duration_for_ramp_share(self, length: float, speed: float, share: float) -> float:
        """The duration T whose top speed is ``speed`` when the ramps last ``share``·T."""
        return length / (speed * (1 - share))

    def _ramp(self, t: np.ndarray, V: float, ramp: float):
        """s, ṡ, s̈ at times 0 ≤ t < ramp of the ramp up to V."""
        raise NotImplementedError

    def profile(self, t, length: float, duration: float, ramp: float):
        """s(t), ṡ, s̈ at the times ``t`` (arrays)."""
        t = np.asarray(t, dtype=float)
        s, v, a = (np.zeros_like(t) for _ in range(3))
        done = t >= duration
        s[done] = length
        V = length / (duration - ramp)
        up = t < ramp
        down = (t > duration - ramp) & ~done
        mid = ~(up | down | done)
        s[up], v[up], a[up] = self._ramp(t[up], V, ramp)
        su, vu, au = self._ramp(duration - t[down], V, ramp)  # time left: the mirror image of the ramp up
        s[down], v[down], a[down] = length - su, vu, -au
        s[mid] = 0.5 * V * ramp + V * (t[mid] - ramp)
        v[mid] = V
        return s, v, a


@dataclass(frozen=True)
class _Cosine(SpeedProfile):
    def _ramp(self, t, V, ramp):
        w = np.pi / ramp
        return 0.5 * V * (t - np.sin(w * t) / w), 0.5 * V * (1 - np.cos(w * t)), 0.5 * V * w * np.sin(w * t)


@dataclass(frozen=True)
class _Trapezoid(SpeedProfile):
    def _ramp(self, t, V, ramp):
        acc = V / ramp
        return 0.5 * acc * t**2, acc * t, np.full_like(t, acc)


@dataclass(frozen=True)
class _MinimumJerk(SpeedProfile):
    ramps = False

    def cruise_speed(self, length, duration, ramp):
        return MJ_PEAK * length / duration

    def duration_for_speed(self, length, speed, ramp):
        return MJ_PEAK * length / speed

    def duration_for_ramp_share(self, length, speed, share):
        return MJ_PEAK * length / speed

    def profile(self, t, length, duration, ramp):
        t = np.asarray(t, dtype=float)
        s, v, a = (np.zeros_like(t) for _ in range(3))
        s[t >= duration] = length
        m = (t < duration) & (t > 0)
        x = t[m] / duration
        s[m] = length * x**3 * (10 - 15 * x + 6 * x**2)
        v[m] = length / duration * 30 * x**2 * (1 - x) ** 2
        a[m] = length / duration**2 * 60 * x * (1 - x) * (1 - 2 * x)
        return s, v, a


#: Every speed profile by its name in a design file.
SPEED_PROFILES: dict[str, SpeedProfile] = {
    p.name: p for p in (_Cosine("cosine"), _Trapezoid("trapezoid"), _MinimumJerk("minimum-jerk"))
}
PROFILES = tuple(SPEED_PROFILES)


def _of(profile: str) -> SpeedProfile:
    try:
        return SPEED_PROFILES[profile]
    except KeyError:
        raise ValueError(f"unknown speed profile {profile!r}: one of {', '.join(PROFILES)}") from None


def cruise_speed(profile: str, length: float, duration: float, ramp: float) -> float:
    """The top speed of the profile (m/s)."""
    return _of(profile).cruise_speed(length, duration, ramp)


def duration_for_speed(profile: str, length: float, speed: float, ramp: float) -> float:
    """The duration a cruise ``speed`` gives (the inverse of :func:`cruise_speed`)."""
    return _of(profile).duration_for_speed(length, speed, ramp)


def duration_for_ramp_share(profile: str, length: float, speed: float, share: float) -> float:
    """The duration T whose top speed is ``speed`` when the ramps last ``share``·T."""
    return _of(profile).duration_for_ramp_share(length, speed, share)


def speed_profile(t, length: float, duration: float, ramp: float, profile: str = "cosine"):
    """s(t), ṡ, s̈ at the times ``t`` (arrays)."""
    return _of(profile).profile(t, length, duration, ramp)
