"""The inverse model's own parameters (beyond LWPR's), declared once: the model's constructor
and the configuration's ``[lwpr]`` section check against this table."""

from __future__ import annotations

import math

from motorlearn.constraints import Interval, Options

__all__ = ["PARAMETERS"]

PARAMETERS = {
    # scale of eq. 3.5's initial metric, init_D = h·diag(1/σ²)
    "h": Interval(0.0, math.inf, "neither"),
    # floor of σ² (normalised units) in eq. 3.5
    "variance_floor": Interval(0.0, math.inf, "neither"),
    # eq. 3.5's σ² of the force inputs: this session's ("session", as printed) or the smallest
    # over the sessions so far ("narrowest")
    "force_metric": Options(("session", "narrowest")),
    # cap of the force inputs' σ in eq. 3.5 [N] (0: no cap)
    "force_sigma_max": Interval(0.0, math.inf, "left"),
}
