"""LWPR-FEL without the force input: the ablation of the paper's key idea.

The same inverse model as :class:`~motorlearn.learning.lwpr_model.LWPRInverseModel` (Table 2's
normalisation, eq. 3.5's metric, feedback-error learning) with the two interaction-force inputs
removed: LWPR(6 → 2) on (x, y, ẋ, ẏ, ẍ, ÿ) of the desired trajectory. Its receptive fields live
in the 6-D space of the desired state, so it cannot tell two environments apart by the force
they produce; it must represent their average wherever the desired movements coincide.

The loop still hands the model 8-wide inputs (the measured force is recorded); this model uses
only the first six. The compiled movement kernel of the 8-input model serves it unchanged: the
LWPR kernels read the first ``n_in`` = 6 columns of the input, so the force columns never reach
the network (no zeroing is involved).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from motorlearn.learning.interface import Step
from motorlearn.learning.lwpr_model import LWPRInverseModel

__all__ = ["N_DESIRED_INPUTS", "LWPRNoForceInverseModel"]

N_DESIRED_INPUTS = 6
"""(x, y, ẋ, ẏ, ẍ, ÿ): the desired hand state, the model's only inputs."""


class LWPRNoForceInverseModel(LWPRInverseModel):
    """LWPR(6 → 2) inverse model of the desired trajectory alone (see the module docstring).

    Takes the parameters of :class:`LWPRInverseModel`; ``input_ranges`` keeps its 8 rows (the
    force rows are unused) so that both models read the same configuration.
    """

    n_in = 8  # the loop's input width; the network sees N_DESIRED_INPUTS of them
    sees_force = False
    name = "lwpr_no_force"
    label = "LWPR without force input"
    short = "LWPR-noF"

    def __init__(self, input_ranges: Any, output_ranges: Any, *, h: float = 0.5,
                 variance_floor: float = 1e-3, initial_D: float = 25.0,
                 **lwpr_kwargs: Any) -> None:
        from motorlearn.lwpr import LWPR

        super().__init__(input_ranges, output_ranges, h=h, variance_floor=variance_floor,
                         initial_D=initial_D, **dict(lwpr_kwargs))
        diag_only = lwpr_kwargs.pop("diag_only", True)
        self.lwpr = LWPR(N_DESIRED_INPUTS, 2, init_D=initial_D, diag_only=diag_only,
                         **lwpr_kwargs)

    @classmethod
    def from_config(cls, config: Any) -> LWPRNoForceInverseModel:
        """The ablated model with the hyper-parameters of a reproduction ``Config``."""
        import dataclasses

        from motorlearn.lwpr.parameters import PARAMETERS as LWPR_PARAMETERS

        lw = config.lwpr
        # every LWPR hyper-parameter of [lwpr] by name (as the model with the force input);
        # of the model's own, eq. 3.5's h and floor (the force-metric keys have no input here)
        lwpr = {f.name: getattr(lw, f.name) for f in dataclasses.fields(lw)
                if f.name in LWPR_PARAMETERS}
        return cls(config.normalisation.input_ranges(), config.normalisation.output_ranges(),
                   h=lw.h, variance_floor=lw.variance_floor, **lwpr)

    def normalise_inputs(self, x: np.ndarray) -> np.ndarray:
        """Table 2's normalisation of the six desired-state inputs, (6,) or (N, 6), from 8-wide
        inputs (the force columns are dropped): eq. 3.5's metric and :meth:`most_active_rf` live in
        this 6-D space."""
        return super().normalise_inputs(x)[..., :N_DESIRED_INPUTS]

    def feedforward(self, step: Step) -> np.ndarray:
        xn = (step.x - self._in_mid) * self._in_scale
        self._prev_step = step
        self._prev_xn = xn
        yn = self.lwpr.predict(xn[:N_DESIRED_INPUTS], fill_value=0.0)
        return yn * self._out_half + self._out_mid

    def learn(self, step: Step, target: np.ndarray) -> None:
        xn = self._prev_xn if step is self._prev_step else (step.x - self._in_mid) * self._in_scale
        np.subtract(target, self._out_mid, out=self._yn)
        self._yn /= self._out_half
        self.lwpr.update(xn[:N_DESIRED_INPUTS], self._yn)
