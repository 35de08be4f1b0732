"""``Path.sample_each``: a path sampled at many times at once equals ``sample(t)`` at each, bitwise.

The trajectory controller's kernel reads the reference from a table computed before the run
(``kernel_table``), while the engine used to call ``sample(t)`` tick by tick with a float ``t``.
numpy squares a float64 scalar with libm's ``pow`` and an array with a multiplication; the two
differ in the last bit about once in a thousand, and the encoder's ``floor`` can turn one such bit
into a different trajectory. So the table must be the scalar evaluation, element by element.
"""

from __future__ import annotations

import numpy as np
import pytest

from wheelsim.planning.paths import Circle, FigureEight, Line, Path

PATHS = {
    "line_trapezoid": Line((0.1, 0.0), (2.1, 0.0), 0.1, 0.05),
    "line_triangle": Line((1.0, 2.0), (1.3, 2.2), 1.0, 0.3),
    "line_step": Line((0.5, 0.4), (3.5, 1.0), 0.1),
    "circle": Circle((0.1, 0.5), 0.5, 0.1, -np.pi / 2),
    "circle_clockwise": Circle((0.3, -0.1), 0.7, -0.25, 0.4),
    "figure_eight": FigureEight((0.2, 0.1), 1.3, 17.0),
}


class Wrapped(Path):
    """A user path with only ``sample``: the default ``sample_each`` samples one time at a time."""

    def __init__(self, inner):
        self.inner = inner

    def sample(self, t):
        return self.inner.sample(t)


def _times():
    rng = np.random.default_rng(0)
    # tick times as the loop forms them ((tick * period_steps) * dt) and arbitrary ones, before 0 too
    return np.concatenate([(np.arange(6000) * 10) * 1e-3, rng.uniform(-2.0, 80.0, 6000)])


@pytest.mark.parametrize("name", sorted(PATHS))
def test_sample_each_is_sample_at_each_time_bitwise(name):
    path = PATHS[name]
    times = _times()
    for p in (path, Wrapped(path)):
        pos, vel = p.sample_each(times)
        assert pos.shape == vel.shape == (len(times), 2)
        for i, t in enumerate(times.tolist()):
            want_pos, want_vel = path.sample(t)
            assert np.array_equal(pos[i], want_pos) and np.array_equal(vel[i], want_vel), (name, t)


def test_the_array_evaluation_alone_would_not_do():
    """The reason for ``sample_each``: somewhere the plain array evaluation of the trapezoid differs
    from the scalar one in the last bit, and ``sample_each`` does not."""
    path = PATHS["line_trapezoid"]
    times = np.random.default_rng(0).uniform(-5.0, 100.0, 200_000)
    scalar = np.array([path._profile(t)[0] for t in times.tolist()])
    assert np.array_equal(path._profile(times, each=True)[0], scalar)
    if np.array_equal(path._profile(times)[0], scalar):  # pragma: no cover - depends on numpy's pow
        pytest.skip("this numpy squares float64 scalars and arrays alike")


def test_empty_times():
    for p in (PATHS["line_trapezoid"], Wrapped(PATHS["circle"])):
        pos, vel = p.sample_each(np.zeros(0))
        assert pos.shape == vel.shape == (0, 2)
