"""The inverse model's own parameters (beyond LWPR's), declared once: the model's constructor
and the configuration's ``[lwpr]`` section check against this table (the defaults are the
constructor's)."""

from __future__ import annotations

import math

from motorlearn.constraints import Interval, Options, Param

__all__ = ["PARAMETERS"]

PARAMETERS: dict[str, Param] = {p.name: p for p in (
    Param("h", None, Interval(0.0, math.inf, "neither"), "",
          "scale of eq. 3.5's initial metric, init_D = h·diag(1/σ²)"),
    Param("variance_floor", None, Interval(0.0, math.inf, "neither"), "normalised units²",
          "floor of σ² in eq. 3.5"),
    Param("force_metric", None, Options(("session", "narrowest")), "",
          "eq. 3.5's σ² of the force inputs: this session's (\"session\", as printed) or the "
          "smallest over the sessions so far (\"narrowest\")"),
    Param("force_sigma_max", None, Interval(0.0, math.inf, "left"), "N",
          "cap of the force inputs' σ in eq. 3.5 (0: no cap)"),
)}
