"""motorlearn: acquisition and retention of internal models of arm dynamics.

An implementation of Lonini, Dipietro, Zollo, Guglielmelli & Krebs (2009),
"An Internal Model for Acquisition and Retention of Motor Learning During Arm
Reaching", Neural Computation 21:2009-2027, with the LWPR regressor of
Vijayakumar, D'Souza & Schaal (2005) and the multiple-model baselines
(MOSAIC, HMM-MOSAIC) that the paper argues against.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("motorlearn")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__contract_version__", "__version__"]


def __getattr__(name: str) -> object:
    """``__contract_version__``: the version of the learner contract
    (:data:`motorlearn.learning.compiled.CONTRACT_VERSION`, ``ML_CONTRACT_VERSION`` of
    ``learning/contract.h``: the two C functions and the step layout, and the declarations a
    model class makes, :class:`motorlearn.learning.interface.InverseModelBase`). A model may
    declare the version it was written for (``contract_version``); the registry refuses it
    when it differs."""
    if name == "__contract_version__":
        from motorlearn.learning.compiled import CONTRACT_VERSION

        return CONTRACT_VERSION
    raise AttributeError(f"module 'motorlearn' has no attribute {name!r}")
