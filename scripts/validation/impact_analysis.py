"""Findings of one impact run (paper Sec. III B-C, Figs. 7-14) from its observables.

Everything here works on the time series of one run in the paper's units: t in R/c_f, the mean
LSM node velocity v_x in units of v0, and (when the run wrote them) the number of LSM nodes in
contact with the wall. The figure driver (impact_figures.py) turns these per-run numbers into the
per-figure findings (rebound speed, contact time, bound or escaped, oscillation frequency and
damping of a bound shell).
"""
import math

import numpy as np


def contact_episodes(t, contact):
    """[(start, end)] times of the contiguous intervals with contact > 0 (end = first sample
    without contact after it, or None when the run ends in contact)."""
    if contact is None:
        return []
    on = np.asarray(contact) > 0
    episodes, start = [], None
    for i, c in enumerate(on):
        if c and start is None:
            start = t[i]
        elif not c and start is not None:
            episodes.append((float(start), float(t[i])))
            start = None
    if start is not None:
        episodes.append((float(start), None))
    return episodes


def first_contact_from_velocity(t, v, tolerance=0.01):
    """Time at which |v - v(0)| first exceeds `tolerance` (v in units of v0): the wall has begun
    to act (used when the run has no contact_nodes observable)."""
    off = np.nonzero(np.abs(v - v[0]) > tolerance)[0]
    return float(t[off[0]]) if len(off) else None


def upward_zero_crossing(t, v, after=0.0):
    """First time after `after` at which v goes from < 0 to >= 0 (linear interpolation): the
    shell's mean velocity reverses (the moment of maximum compression)."""
    for i in range(1, len(v)):
        if t[i] > after and v[i - 1] < 0 <= v[i]:
            return float(t[i - 1] + (t[i] - t[i - 1]) * (-v[i - 1]) / (v[i] - v[i - 1]))
    return None


def zero_crossings(t, y):
    """All sign changes of y (linear interpolation), in time order."""
    out = []
    for i in range(1, len(y)):
        if (y[i - 1] < 0 <= y[i]) or (y[i - 1] >= 0 > y[i]):
            out.append(float(t[i - 1] + (t[i] - t[i - 1]) * (-y[i - 1]) / (y[i] - y[i - 1])))
    return out


def swing_crossings(t, y, band_fraction=0.1):
    """Zero crossings of y that separate swings reaching beyond +-band (band_fraction of max|y|):
    the lattice noise of a strongly damped tail crosses zero often but never leaves the band."""
    band = band_fraction * float(np.max(np.abs(y)))
    out, state, last_zero = [], 0, None
    for i in range(1, len(y)):
        if (y[i - 1] < 0 <= y[i]) or (y[i - 1] >= 0 > y[i]):
            last_zero = float(t[i - 1] + (t[i] - t[i - 1]) * (-y[i - 1]) / (y[i] - y[i - 1]))
        s = 1 if y[i] > band else (-1 if y[i] < -band else 0)
        if s != 0 and s != state:
            if state != 0 and last_zero is not None:
                out.append(last_zero)
            state = s
    return out


def damped_oscillation(t, v):
    """Fits v = c + A exp(-gamma t) cos(omega t + phi) to a window (t in R/c_f): returns
    {omega, gamma, amplitude, offset, periods, rms_residual} or None when the window holds fewer
    than two swings out of the noise band (swing_crossings; overdamped or too short).

    The starting guess comes from the zero crossings of v - mean (half a period apart), the fit
    is scipy's least squares; `amplitude` is A at the window's start, in the units of v."""
    from scipy.optimize import curve_fit

    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    crossings = swing_crossings(t, v - v.mean())
    if len(crossings) < 2:
        return None
    half = np.diff(crossings)
    omega0 = math.pi / float(np.median(half))
    # The fit window ends half a period after the last swing out of the noise band.
    keep = t <= crossings[-1] + float(np.median(half))
    t, v = t[keep], v[keep]
    t0 = t[0]
    tau = t - t0

    def model(x, c, a, gamma, omega, phi):
        return c + a * np.exp(-gamma * x) * np.cos(omega * x + phi)

    amp0 = 0.5 * (v.max() - v.min())
    best = None
    for phi0 in np.linspace(-math.pi, math.pi, 8, endpoint=False):
        try:
            p, _ = curve_fit(model, tau, v, p0=[v.mean(), amp0, 0.0, omega0, phi0], maxfev=20000)
        except (RuntimeError, ValueError):
            continue
        r = float(np.sqrt(np.mean((model(tau, *p) - v) ** 2)))
        if best is None or r < best[1]:
            best = (p, r)
    if best is None:
        return None
    (c, a, gamma, omega, phi), rms = best
    if a < 0:
        a, phi = -a, phi + math.pi
    omega = abs(omega)
    decrement = log_decrement(t, v)
    out = {"omega": float(omega), "gamma": float(gamma), "amplitude": float(a),
           "offset": float(c), "periods": float(omega * (t[-1] - t0) / (2 * math.pi)),
           "rms_residual": rms, "window": [float(t0), float(t[-1])],
           "omega_from_zero_crossings": float(omega0), "gamma_log_decrement": decrement,
           "fit": "accepted"}
    # A fit that wandered off (a strongly damped signal whose tail is lattice noise) is
    # replaced by the zero-crossing frequency and the log decrement of the first half-swings.
    if not (0.5 * omega0 <= omega <= 2.0 * omega0) or gamma < -0.05 * omega:
        out.update({"omega": float(omega0), "gamma": decrement, "fit": "rejected (omega "
                    f"{omega:.3g}, gamma {gamma:.3g}): zero crossings and log decrement used"})
    return out


def log_decrement(t, v, count=3):
    """Damping rate from the first `count` half-swings of v - mean: the slope of ln|extremum|
    against the time of the extremum (None with fewer than two half-swings)."""
    y = v - v.mean()
    crossings = swing_crossings(t, y)
    amps, times = [], []
    for a, b in zip(crossings, crossings[1:]):
        m = (t >= a) & (t <= b)
        if m.sum() < 3:
            continue
        k = int(np.argmax(np.abs(y[m])))
        amps.append(abs(float(y[m][k])))
        times.append(float(t[m][k]))
        if len(amps) == count:
            break
    if len(amps) < 2:
        return None
    return float(-np.polyfit(times, np.log(amps), 1)[0])


def impact_findings(t, v, wall_distance, contact=None, bound_window=0.3):
    """The numbers the paper's findings are about, for one run.

    t: time in R/c_f; v: mean v_x in units of v0 (starts at -1); wall_distance: x of the centre
    of mass minus the wall position, in R; contact: nodes in contact per sample (or None).
    The last `bound_window` of the run decides bound or escaped: escaped = no contact in it (or,
    without contact data, no wall force felt: v constant to 1 %), the mean velocity away from
    the wall and the distance growing."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    d = np.asarray(wall_distance, dtype=float)
    out = {"duration": float(t[-1]), "initial_velocity": float(v[0]), "final_velocity": float(v[-1])}
    episodes = contact_episodes(t, contact)
    out["contact_episodes"] = len(episodes)
    if episodes:
        start, end = episodes[0]
        out["contact_start"] = start
        out["contact_end"] = end
        out["contact_time"] = None if end is None else end - start
    else:
        start = first_contact_from_velocity(t, v)
        out["contact_start"] = start
        out["contact_end"] = None
        out["contact_time"] = None
    out["reversal_time"] = upward_zero_crossing(t, v, after=start or 0.0)
    out["min_wall_distance"] = float(d.min())

    tail = t >= t[-1] - bound_window * (t[-1] - t[0])
    if contact is not None:
        touching_late = bool(np.any(np.asarray(contact)[tail] > 0))
    else:
        touching_late = bool(np.ptp(v[tail]) > 0.01 and np.any(np.diff(v[tail]) != 0))
    slope = float(np.polyfit(t[tail], d[tail], 1)[0])  # in R per R/c_f
    out["late_mean_velocity"] = float(v[tail].mean())
    out["late_distance_slope"] = slope
    out["escaped"] = bool(not touching_late and v[tail].mean() > 0 and slope > 0)

    # Rebound speed: the mean velocity once the shell has left the wall for good (the last
    # contact episode ended and no other follows), or over the late window without contact data.
    last_end = episodes[-1][1] if episodes else None
    if last_end is not None and (out["escaped"] or len(episodes) == 1):
        after = t >= last_end
        out["rebound_velocity"] = float(v[after].mean())
        out["rebound_velocity_spread"] = float(np.ptp(v[after]))
        out["rebound_samples"] = int(after.sum())
    elif contact is None and out["escaped"]:
        out["rebound_velocity"] = float(v[tail].mean())
        out["rebound_velocity_spread"] = float(np.ptp(v[tail]))
        out["rebound_samples"] = int(tail.sum())
    else:
        out["rebound_velocity"] = None

    if not out["escaped"] and out["reversal_time"] is not None:
        window = t >= out["reversal_time"]
        fit = damped_oscillation(t[window], v[window])
        out["oscillation"] = fit
        # Half of the first peak-to-trough swing after the reversal: the paper's "amplitude of
        # the oscillations in the averaged velocity", independent of the fit.
        w = v[window]
        crossings = zero_crossings(t[window], w - w.mean())
        if len(crossings) >= 3:
            first = (t >= crossings[0]) & (t <= crossings[2])
            out["first_swing_amplitude"] = float(0.5 * np.ptp(v[first]))
    return out


def monotone(values, increasing=True):
    """True when the sequence strictly increases (or decreases)."""
    pairs = list(zip(values, values[1:]))
    return all((b > a) if increasing else (b < a) for a, b in pairs) if pairs else False
