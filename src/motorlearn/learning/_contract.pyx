"""The learner contract's constants, as compiled into the core (see ``contract.h``)."""

from motorlearn.learning.contract cimport (
    ML_CONTRACT_VERSION, ML_ERROR, ML_LEARN_GROW, ML_LEARN_REFUSED, ML_OK, ML_STEP_SIZE,
)

CONTRACT_VERSION = ML_CONTRACT_VERSION
STEP_SIZE = ML_STEP_SIZE
OK = ML_OK
LEARN_GROW = ML_LEARN_GROW
LEARN_REFUSED = ML_LEARN_REFUSED
ERROR = ML_ERROR
