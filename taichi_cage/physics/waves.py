"""Linear waves on a uniform current (001 §2.1, eqs. 1-6) and irregular seas from a JONSWAP
spectrum (003 §2; docs/physics.md §7.5).

A sea is a sum of linear components travelling along one direction in water of depth d on a
current U along that direction. Component i has amplitude a_i, apparent (fixed-frame) angular
frequency ω_i and phase φ_i; its wave number solves the Doppler-shifted dispersion relation

    ω = ω_r + k U,    ω_r² = g k tanh(k d)                                   (001 eq. 1)

and with θ = k s − ω t + φ (s the distance along the wave direction)

    η   = a cos θ
    u_s = U + a ω_r cosh k(z+d) / sinh(k d) · cos θ                           (001 eqs. 4-6)
    u_z =     a ω_r sinh k(z+d) / sinh(k d) · sin θ

The wave part of the velocity is what this module returns (the current is added by the
caller, with its shielding). Accelerations are material derivatives (see
:meth:`Sea.acceleration`), what a Morison inertia term needs. Linear theory says nothing above
the mean level under a crest: ``stretching="none"`` extrapolates the profile there;
``"wheeler"`` (Wheeler 1970; DNV-RP-C205 §3.2.3) evaluates it at the stretched height
z' = d (z − η) / (d + η), so the velocity at the instantaneous surface is the mean-level
value and the profile is squeezed into the trough. Either way the load stops at the
instantaneous surface, which the solver checks per node.

Numpy only: the solver copies the components into Taichi fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

G = 9.81


def solve_wavenumber(omega, depth: float, current: float = 0.0, g: float = G) -> np.ndarray:
    """k > 0 with ω = sqrt(g k tanh(k d)) + k U for each apparent frequency ω (001 eq. 1).

    Newton on f(k) = sqrt(g k tanh kd) + kU − ω from the still-water deep/shallow guess.
    Raises ValueError when a component cannot travel against the current (ω_r ≤ 0, wave
    blocking)."""
    omega = np.atleast_1d(np.asarray(omega, float))
    if np.any(omega <= 0):
        raise ValueError("wave frequencies must be positive")
    if depth <= 0:
        raise ValueError("water depth must be positive")
    # still-water guess (Fenton & McKee 1990, explicit within 1.5 %)
    k0 = omega**2 / g
    k = k0 / np.tanh((k0 * depth) ** 0.75) ** (2 / 3)
    for _ in range(100):
        th = np.tanh(k * depth)
        wr = np.sqrt(g * k * th)
        f = wr + k * current - omega
        dwr = g * (th + k * depth * (1 - th**2)) / (2 * np.maximum(wr, 1e-300))
        step = f / (dwr + current)
        k_new = np.where(k - step > 0, k - step, 0.5 * k)
        if np.all(np.abs(k_new - k) <= 1e-14 * k):
            k = k_new
            break
        k = k_new
    wr = np.sqrt(g * k * np.tanh(k * depth))
    if np.any(wr <= 0) or np.any(np.abs(wr + k * current - omega) > 1e-9 * omega):
        raise ValueError(f"no travelling wave for ω = {omega} rad/s on a {current} m/s current "
                         "(blocked by the current)")
    return k


@dataclass(frozen=True)
class Sea:
    """A sum of linear components along ``direction_deg`` (from +x towards +y)."""

    amplitude_m: np.ndarray
    omega_rad_s: np.ndarray  # apparent (fixed-frame) angular frequencies
    phase_rad: np.ndarray
    depth_m: float
    current_m_s: float = 0.0  # current component along the wave direction
    direction_deg: float = 0.0
    g: float = G
    stretching: str = "none"  # "none" (extrapolated above the mean level) or "wheeler"

    def __post_init__(self):
        for name in ("amplitude_m", "omega_rad_s", "phase_rad"):
            object.__setattr__(self, name, np.atleast_1d(np.asarray(getattr(self, name),
                                                                    float)))
        k = solve_wavenumber(self.omega_rad_s, self.depth_m, self.current_m_s, self.g)
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "omega_r", self.omega_rad_s - k * self.current_m_s)

    @property
    def unit(self) -> np.ndarray:
        d = math.radians(self.direction_deg)
        return np.array([math.cos(d), math.sin(d), 0.0])

    def _theta(self, x, t):
        x = np.asarray(x, float)
        s = x[..., 0] * self.unit[0] + x[..., 1] * self.unit[1]
        return (s[..., None] * self.k - self.omega_rad_s * np.asarray(t, float)[..., None]
                + self.phase_rad)

    def elevation(self, x, t) -> np.ndarray:
        """η at horizontal positions ``x`` (..., ≥2) and times ``t`` (broadcast)."""
        return np.sum(self.amplitude_m * np.cos(self._theta(x, t)), axis=-1)

    def profile_height(self, x, t) -> np.ndarray:
        """The height the profiles are evaluated at: z, or Wheeler's d (z − η) / (d + η)."""
        x = np.asarray(x, float)
        z = x[..., 2]
        if self.stretching == "wheeler":
            eta = self.elevation(x, t)
            d = self.depth_m
            z = d * (z - eta) / (d + eta)
        return z

    def _profiles(self, z):
        """cosh k(z+d)/sinh kd and sinh k(z+d)/sinh kd, in decaying exponentials (no
        overflow for short components in deep water; the kernels use the same form)."""
        k, d = self.k, self.depth_m
        z = np.asarray(z, float)[..., None]
        den = 1.0 - np.exp(-2.0 * k * d)
        up, dn = np.exp(k * z), np.exp(-k * (z + 2.0 * d))
        return (up + dn) / den, (up - dn) / den

    def velocity(self, x, t) -> np.ndarray:
        """Wave particle velocity (without the current) at points ``x`` (..., 3)."""
        x = np.asarray(x, float)
        th = self._theta(x, t)
        ch, sh = self._profiles(self.profile_height(x, t))
        amp = self.amplitude_m * self.omega_r
        us = np.sum(amp * ch * np.cos(th), axis=-1)
        uz = np.sum(amp * sh * np.sin(th), axis=-1)
        return np.stack([us * self.unit[0], us * self.unit[1], uz], axis=-1)

    def acceleration(self, x, t, convective: bool = True) -> np.ndarray:
        """Acceleration of the water at points ``x`` (..., 3): the material derivative
        Du/Dt = ∂u/∂t + ((U + u)·∇) u — what the pressure gradient gives a water particle,
        the Froude-Krylov and added-mass load of a Morison term. With the current U it is
        first order (it turns ω into ω_r: ∂u/∂t + U ∂u/∂s ∝ ω_r); the wave's own convection
        is second order but keeps a body carried by the water on its orbit when the
        kinematics are taken at its instantaneous position. ``convective=False``: ∂u/∂t."""
        x = np.asarray(x, float)
        th = self._theta(x, t)
        ch, sh = self._profiles(self.profile_height(x, t))
        amp = self.amplitude_m * self.omega_r
        c, s_ = np.cos(th), np.sin(th)
        a_s = np.sum(amp * self.omega_rad_s * ch * s_, axis=-1)
        a_z = np.sum(-amp * self.omega_rad_s * sh * c, axis=-1)
        if convective:
            k = self.k
            us = self.current_m_s + np.sum(amp * ch * c, axis=-1)
            uz = np.sum(amp * sh * s_, axis=-1)
            dus_ds = np.sum(-amp * k * ch * s_, axis=-1)
            dus_dz = np.sum(amp * k * sh * c, axis=-1)  # = duz_ds (irrotational)
            duz_dz = np.sum(amp * k * ch * s_, axis=-1)
            a_s = a_s + us * dus_ds + uz * dus_dz
            a_z = a_z + us * dus_dz + uz * duz_dz
        return np.stack([a_s * self.unit[0], a_s * self.unit[1], a_z], axis=-1)


def regular_wave(height_m: float, period_s: float, depth_m: float, current_m_s: float = 0.0,
                 direction_deg: float = 0.0, phase_rad: float = 0.0, g: float = G) -> Sea:
    """One component of height H and apparent period T (001: T is what a fixed gauge sees)."""
    return Sea(np.array([height_m / 2]), np.array([2 * math.pi / period_s]),
               np.array([phase_rad]), depth_m, current_m_s, direction_deg, g)


def jonswap_spectrum(omega, hs_m: float, tp_s: float, gamma: float = 3.3) -> np.ndarray:
    """JONSWAP S(ω) [m² s] (docs/physics.md §7.5; DNV-RP-C205's
    normalising factor):
    S = (1 − 0.287 ln γ) S_PM γ^exp(−(ω−ω_p)²/(2σ²ω_p²)), σ = 0.07 (ω ≤ ω_p) / 0.09,
    S_PM = 5/16 Hs² ω_p⁴ ω⁻⁵ exp(−5/4 (ω_p/ω)⁴)."""
    w = np.asarray(omega, float)
    wp = 2 * math.pi / tp_s
    s_pm = 5 / 16 * hs_m**2 * wp**4 / w**5 * np.exp(-1.25 * (wp / w) ** 4)
    sigma = np.where(w <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-((w - wp) ** 2) / (2 * sigma**2 * wp**2))
    return (1 - 0.287 * math.log(gamma)) * s_pm * peak


def jonswap_sea(hs_m: float, tp_s: float, depth_m: float, *, gamma: float = 3.3,
                n_components: int = 200, f_min_hz: float | None = None,
                f_max_hz: float | None = None, seed: int = 0, current_m_s: float = 0.0,
                direction_deg: float = 0.0, g: float = G) -> Sea:
    """Irregular sea: ``n_components`` equally spaced frequencies over [f_min, f_max] (default
    0.5–10 × the peak frequency; 003 uses 200 over 0.0482–0.9632 Hz), amplitudes
    sqrt(2 S(ω) Δω), phases uniform from ``seed`` (the same seed, the same sea)."""
    fp = 1 / tp_s
    f_lo = 0.5 * fp if f_min_hz is None else f_min_hz
    f_hi = 10 * fp if f_max_hz is None else f_max_hz
    if not 0 < f_lo < f_hi:
        raise ValueError("need 0 < f_min < f_max")
    f = np.linspace(f_lo, f_hi, n_components)
    dw = 2 * math.pi * (f[1] - f[0]) if n_components > 1 else 2 * math.pi * f_lo
    w = 2 * math.pi * f
    amp = np.sqrt(2 * jonswap_spectrum(w, hs_m, tp_s, gamma) * dw)
    phase = np.random.default_rng(seed).uniform(0, 2 * math.pi, n_components)
    return Sea(amp, w, phase, depth_m, current_m_s, direction_deg, g)


def significant_height(sea: Sea) -> float:
    """H_m0 = 4 sqrt(m0) of the discrete components (m0 = Σ a²/2)."""
    return 4 * math.sqrt(0.5 * float(np.sum(sea.amplitude_m**2)))
