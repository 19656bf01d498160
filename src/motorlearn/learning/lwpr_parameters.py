"""The inverse model's own parameters (beyond LWPR's), declared once: the model's constructor
and the configuration's ``[lwpr]`` section check against this table."""

from __future__ import annotations

import math

from motorlearn.constraints import Interval

__all__ = ["PARAMETERS"]

PARAMETERS = {
    # scale of eq. 3.5's initial metric, init_D = h·diag(1/σ²)
    "h": Interval(0.0, math.inf, "neither"),
    # floor of σ² (normalised units) in eq. 3.5
    "variance_floor": Interval(0.0, math.inf, "neither"),
}
