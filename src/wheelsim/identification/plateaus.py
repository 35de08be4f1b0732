"""Constant levels ("plateaus") of a noisy logged signal, found robustly.

A bench recording logs the applied voltage with noise (an ADC, a divider, PWM ripple), so two
neighbouring samples of one constant step differ by about sqrt(2) sigma: splitting where they
differ by more than a fixed tolerance (:func:`wheelsim.models.motor_identification.voltage_segments`)
breaks every step into pieces once sigma is comparable with the tolerance. Here the signal is
first median filtered, which keeps the edges of steps sharp while it removes the noise (Tukey
1977; Gallagher & Wise 1981 on median-filter root signals), then grouped into runs whose samples
stay within a tolerance of the run's mean so far, and runs shorter than a minimum dwell are
treated as transitions, not plateaus. The tolerance follows the noise, estimated robustly from
the median absolute deviation of the first differences (Hampel 1974): for white noise of standard
deviation sigma, MAD(diff x) = 0.6745 sqrt(2) sigma, and the few large differences at the steps
do not move a median.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

__all__ = ["Plateau", "noise_std", "find_plateaus"]

#: MAD of a standard normal variable: sigma = MAD / 0.6745 (Hampel 1974)
_MAD_NORMAL = 0.6744897501960817


@dataclass(frozen=True)
class Plateau:
    """A run of samples at one constant level.

    Attributes
    ----------
    start, stop
        First index and one-past-last index of the run.
    level
        Mean of the raw (unfiltered) samples of the run.
    """

    start: int
    stop: int
    level: float


def noise_std(signal) -> float:
    """Robust standard deviation of the white noise on a piecewise-constant signal.

    .. math:: \\hat\\sigma = \\frac{\\operatorname{median}|\\Delta x - \\operatorname{median}\\Delta x|}{0.6745 \\sqrt 2}

    (Hampel 1974); 0 for a noise-free signal such as a logged PWM duty.
    """
    x = np.asarray(signal, dtype=float)
    if x.size < 3:
        return 0.0
    d = np.diff(x)
    return float(np.median(np.abs(d - np.median(d))) / (_MAD_NORMAL * np.sqrt(2.0)))


def find_plateaus(
    time,
    signal,
    min_dwell: float,
    tolerance: float | None = None,
    kernel: int | None = None,
) -> list[Plateau]:
    """Plateaus of a logged signal: runs at one level lasting at least ``min_dwell`` seconds.

    Parameters
    ----------
    time
        Sample times (T,) [s], increasing.
    signal
        The logged signal (T,), e.g. the armature voltage [V].
    min_dwell
        Shortest plateau [s]; shorter runs are transitions (ramps, filter edges, glitches).
    tolerance
        Largest deviation of a filtered sample from the mean of its plateau so far; default
        ``max(6 sigma, 1e-9 max|x|)`` with sigma from :func:`noise_std`, so a step smaller than
        about six noise deviations is not resolved.
    kernel
        Width (samples, odd) of the median filter; default about a fifth of ``min_dwell``, at
        least 3 samples (a noise-free signal is not filtered).

    Returns
    -------
    list of Plateau, in time order; the level is the mean of the raw samples of each.
    """
    time = np.asarray(time, dtype=float)
    x = np.asarray(signal, dtype=float)
    if time.ndim != 1 or x.shape != time.shape or x.size < 2:
        raise ValueError("time and signal must be 1-D records of the same length (at least 2 samples)")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(time))):
        raise ValueError("time and signal must be finite")
    if np.any(np.diff(time) <= 0):
        raise ValueError("time must be increasing")
    if not min_dwell > 0:
        raise ValueError(f"min_dwell must be positive, got {min_dwell!r}")
    h = float(np.median(np.diff(time)))
    sigma = noise_std(x)
    if tolerance is None:
        tolerance = max(6.0 * sigma, 1e-9 * float(np.max(np.abs(x))), 1e-300)
    if kernel is None:
        kernel = 1 if sigma == 0.0 else max(3, int(round(0.2 * min_dwell / h)) | 1)
    smooth = median_filter(x, size=int(kernel), mode="nearest") if kernel > 1 else x
    # group: a run continues while its filtered samples stay within tolerance of their running mean
    starts = [0]
    total, count = float(smooth[0]), 1
    for k in range(1, x.size):
        value = float(smooth[k])
        if abs(value - total / count) > tolerance:
            starts.append(k)
            total, count = value, 1
        else:
            total += value
            count += 1
    bounds = list(zip(starts, starts[1:] + [x.size]))
    out = []
    for a, b in bounds:
        if time[b - 1] - time[a] + h >= min_dwell:
            out.append(Plateau(int(a), int(b), float(np.mean(x[a:b]))))
    return out
