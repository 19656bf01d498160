/* motorlearn's learner contract: how the control loop calls a learned inverse model.
 *
 * A learner is a state pointer and two functions. The loop (motorlearn/loop/_loop.pyx) calls
 * them once per control step, exactly where the Python path calls the learner's
 * ``feedforward`` and ``learn`` methods (Lonini et al. 2009, eq. 2.5):
 *
 *   at step t:  feedforward(state, step_t, out, diag)     -> tau_FF(t) in out
 *               learn(state, step_{t-1}, target)           target = tau_FF(t-1) + tau_FB(t)
 *
 * ``step`` is ML_STEP_SIZE doubles, physical units (SI):
 *   [0:8)   x: desired hand position x, y [m], velocity [m/s], acceleration [m/s^2], and the
 *           measured interaction force F_x, F_y [N] (the model input of the paper, in order);
 *   [8:10)  q: joint angles (shoulder, elbow) [rad];
 *   [10:12) qd: joint velocities [rad/s];
 *   [12:14) the total torque applied over the previous control interval [N m];
 *   [14]    dt: the control interval [s].
 * ``out`` is n_out doubles [N m], ``diag`` the learner's n_diag per-step diagnostics.
 *
 * Return codes: feedforward returns ML_OK, or ML_ERROR with a Python exception set (only a
 * learner that calls back into Python may fail). learn returns ML_OK, ML_LEARN_GROW (nothing
 * changed: the learner must enlarge its storage, which the loop asks for through Python, and
 * then learn is called again with the new state), ML_LEARN_REFUSED (the sample is refused and
 * nothing changed: the loop replays it through the learner's Python ``learn``, which raises
 * the learner's own error) or ML_ERROR (a Python exception is set).
 *
 * The functions are called without the GIL held and must not assume it; one that needs
 * Python takes the GIL itself. They are called from one thread at a time per state.
 *
 * A compiled learner offers its functions as addresses: a numba @cfunc's ``.address``, a
 * ctypes function pointer's value, or ``<size_t>&fn`` in Cython
 * (motorlearn.learning.compiled.CompiledLearner).
 */
#ifndef MOTORLEARN_CONTRACT_H
#define MOTORLEARN_CONTRACT_H

#define ML_CONTRACT_VERSION 1
#define ML_STEP_SIZE 15
#define ML_STEP_X 0
#define ML_STEP_Q 8
#define ML_STEP_QD 10
#define ML_STEP_TAU_PREV 12
#define ML_STEP_DT 14

#define ML_OK 0
#define ML_LEARN_GROW 1
#define ML_LEARN_REFUSED 2
#define ML_ERROR -1

typedef int (*ml_feedforward_fn)(void *state, const double *step, double *out, double *diag);
typedef int (*ml_learn_fn)(void *state, const double *step, const double *target);

#endif
