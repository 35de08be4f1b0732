"""Guaranteed interval observers (seed 002): four designs, continuous and discrete time.

For ẋ = A x + B u + D w, y = C x + v (or x_{k+1} = A x_k + B u_k + D w_k) with w, v in known boxes
and x(0) in a box, each design returns lower ≤ x ≤ upper at every sample:

1. :func:`cooperative_observer` (Gouzé 2000), gain by a linear program;
2. :func:`transformation_observer` (Raïssi, Efimov & Zolghadri 2012; Mazenc & Bernard 2011);
3. :func:`tnl_observer`, the descriptor design of seed 002 eqs. (32)-(34), corrected;
4. :func:`bank_observer`, an intersected bank of per-state-optimal guaranteed observers.

Standalone: ``obs = transformation_observer(A, B, C, D, w_bounds, v_bounds, x0_box, dt, poles=...)``,
then ``lower, upper = obs.step(u, y)`` per sample, batched over runs ((B, m) and (B, p) arrays).
Each observer is also a kernel block of the compiled loop (:class:`IntervalObserver`).
"""

from ._core import DesignError, IntervalObserver
from .bank import bank_observer
from .cooperative import cooperative_observer
from .descriptor import tnl_observer
from .gains import cooperative_gain, min_width_gain
from .transformation import transformation_observer

__all__ = [
           "DesignError",
           "IntervalObserver",
           "bank_observer",
           "cooperative_gain",
           "cooperative_observer",
           "min_width_gain",
           "tnl_observer",
           "transformation_observer",
]
