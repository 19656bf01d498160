"""The control loop: eq. 2.5's bookkeeping, records, environment switching."""

from __future__ import annotations

import numpy as np
import pytest

from motorlearn.arm import TwoLinkArm
from motorlearn.control import JointPD
from motorlearn.environment import CurlField, MassSpringDamper, NullField
from motorlearn.learning.fel import FeedbackErrorLearning
from motorlearn.learning.interface import InverseModelBase, Step
from motorlearn.loop import MovementRecord, run_movement
from motorlearn.simulation.plant import Plant
from motorlearn.trajectory import minimum_jerk


class Recorder(InverseModelBase):
    """Returns a deterministic, state-dependent τ̂_FF and records every call."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []
        self.n_sessions = 0

    def start_movement(self) -> None:
        self.calls.append(("start",))

    def feedforward(self, step: Step) -> np.ndarray:
        ff = np.array([0.3 * np.sin(40 * step.x[1]) + 0.01 * step.x[6], -0.2 * step.x[3]])
        self.calls.append(("ff", step.x.copy(), ff.copy(), step.q.copy(), step.tau_prev.copy()))
        return ff

    def learn(self, step: Step, target: np.ndarray) -> None:
        self.calls.append(("learn", step.x.copy(), np.array(target, dtype=float)))

    def size(self) -> int:
        return 0

    def diagnostics(self) -> np.ndarray:
        return np.array([float(len(self.calls))])


@pytest.fixture(scope="module")
def setup():
    arm = TwoLinkArm()
    s, e = np.array([0.0, 0.35]), np.array([0.0, 0.55])
    tr = minimum_jerk(s, e, 0.3, 0.001)
    pd = JointPD.from_preset("lonini2009_stable")
    return arm, tr, pd


def test_pseudo_target_is_previous_ff_plus_current_fb(setup):
    arm, tr, pd = setup
    plant = Plant(arm, CurlField(40.0))
    model = Recorder()
    rec = run_movement(plant, tr, pd, model, learn=True)
    n = len(rec)
    ffs = [c for c in model.calls if c[0] == "ff"]
    learns = [c for c in model.calls if c[0] == "learn"]
    assert model.calls[0] == ("start",)
    assert len(ffs) == n
    assert len(learns) == n - 1  # the last sample has no τ_FB(t_N) inside the trajectory
    # the order is learn(t-1) then feedforward(t) at every step t >= 1
    kinds = [c[0] for c in model.calls[1:]]
    assert kinds[0] == "ff"
    assert kinds[1:] == ["learn", "ff"] * (n - 1)
    for t in range(1, n):
        _, x_prev, target = learns[t - 1]
        np.testing.assert_array_equal(x_prev, rec.x[t - 1])
        np.testing.assert_array_equal(target, rec.tau_ff[t - 1] + rec.tau_fb[t])
    # records: what was returned and applied, inputs = desired trajectory + measured force
    np.testing.assert_array_equal(np.array([c[2] for c in ffs]), rec.tau_ff)
    np.testing.assert_array_equal(rec.x[:, 0:2], tr.position)
    np.testing.assert_array_equal(rec.x[:, 2:4], tr.velocity)
    np.testing.assert_array_equal(rec.x[:, 4:6], tr.acceleration)
    np.testing.assert_array_equal(rec.x[:, 6:8], rec.F)
    # tau_prev of Step t is the torque applied over [t-1, t)
    np.testing.assert_array_equal(ffs[0][4], np.zeros(2))
    for t in range(1, n):
        np.testing.assert_array_equal(ffs[t][4], rec.tau[t - 1])
    np.testing.assert_array_equal(np.array([c[3] for c in ffs]), rec.q)
    # the curl force measured at t is the field's force law at the hand's velocity at t
    np.testing.assert_allclose(rec.F[:, 0], -40.0 * rec.v[:, 1], atol=1e-12)
    np.testing.assert_allclose(rec.F[:, 1], 40.0 * rec.v[:, 0], atol=1e-12)
    assert rec.diagnostics.shape == (n, 1)


def test_feedback_torque_is_eq_3_6_and_acceleration_is_interval_mean(setup):
    arm, tr, pd = setup
    rec = run_movement(Plant(arm, NullField()), tr, pd)
    e = rec.q_d - rec.q
    ed = rec.qd_d - rec.qd
    np.testing.assert_allclose(rec.tau_fb, e @ pd.Kp.T + ed @ pd.Kd.T, atol=1e-12)
    np.testing.assert_array_equal(rec.tau_ff, 0.0)
    np.testing.assert_allclose(rec.a[:-1], np.diff(rec.v, axis=0) / 0.001, atol=1e-9)
    # starts at the desired state
    np.testing.assert_allclose(rec.p[0], tr.position[0], atol=1e-12)
    np.testing.assert_allclose(rec.v[0], 0.0, atol=1e-12)


def test_no_learning_leaves_the_model_untouched(setup):
    arm, tr, pd = setup
    model = Recorder()
    run_movement(Plant(arm, NullField()), tr, pd, model, learn=False)
    assert not [c for c in model.calls if c[0] == "learn"]


def test_same_input_same_record(setup):
    arm, tr, pd = setup
    r1 = run_movement(Plant(arm, CurlField()), tr, pd, Recorder(), learn=True)
    r2 = run_movement(Plant(arm, CurlField()), tr, pd, Recorder(), learn=True)
    for k in ("p", "v", "a", "F", "tau_ff", "tau_fb"):
        np.testing.assert_array_equal(getattr(r1, k), getattr(r2, k))


def test_environment_schedule_switches_mid_movement(setup):
    arm, tr, pd = setup
    heavy = MassSpringDamper(5.0, 7.0, 4.0, rest=(0.0, 0.35))
    plant = Plant(arm, NullField())
    rec = run_movement(plant, tr, pd, environment_schedule=[(0.0, NullField()), (0.1, heavy)])
    i_switch = round(0.1 / 0.001)
    assert np.all(rec.env_index[:i_switch] == 0)
    assert np.all(rec.env_index[i_switch:] == 1)
    np.testing.assert_array_equal(rec.F[:i_switch], 0.0)
    # after the switch the measured force is the object's law M a + B v + K (p - p0), the
    # acceleration being the one at t (end of the previous step, close to the interval mean)
    for j in (i_switch + 5, i_switch + 100):
        expected = 5.0 * rec.a[j - 1] + 7.0 * rec.v[j] + 4.0 * (rec.p[j] - np.array([0.0, 0.35]))
        np.testing.assert_allclose(rec.F[j], expected, atol=0.05)
        assert np.linalg.norm(rec.F[j]) > 0.1


def test_refusals(setup):
    arm, tr, pd = setup
    plant = Plant(arm, NullField())
    with pytest.raises(ValueError, match="learn"):
        run_movement(plant, tr, pd, None, learn=True)
    tr2 = minimum_jerk(np.array([0.0, 0.35]), np.array([0.0, 0.55]), 0.3, 0.002)
    with pytest.raises(ValueError, match="trajectory"):
        run_movement(plant, tr2, pd)
    with pytest.raises(ValueError, match="environment_schedule"):
        run_movement(plant, tr, pd, environment_schedule=[(0.2, NullField()), (0.1, NullField())])
    with pytest.raises(ValueError, match="fel"):
        run_movement(plant, tr, pd, Recorder(), fel=FeedbackErrorLearning(Recorder()))


def test_record_slice_and_dict(setup):
    arm, tr, pd = setup
    rec = run_movement(Plant(arm, NullField()), tr, pd)
    part = rec.slice(10, 20)
    assert isinstance(part, MovementRecord) and len(part) == 10
    np.testing.assert_array_equal(part.p, rec.p[10:20])
    d = rec.to_dict()
    assert set(d) >= {"t", "p_d", "p", "a", "F", "tau_ff", "tau_fb", "x", "env_index"}
    with pytest.raises(ValueError, match="i0"):
        rec.slice(5, 5)


def _lwpr_model():
    from motorlearn.experiments.config import load_config
    from motorlearn.learning.lwpr_model import LWPRInverseModel

    return LWPRInverseModel.from_config(load_config())


def test_a_diverging_plant_stops_both_paths_at_the_same_step(setup):
    """A spring too stiff for the 1 ms RK4 step: the compiled and the Python path raise
    PlantDiverged at the same step, after the same number of updates, and leave the plant at
    the movement's initial state; PD alone stops there too."""
    import copy

    from motorlearn.errors import PlantDiverged

    arm, tr, pd = setup
    stiff = MassSpringDamper(1.0, 0.0, 1e8, rest=(0.05, 0.35))
    model = _lwpr_model()
    seen = []
    for compiled in (True, False):
        m = copy.deepcopy(model)
        fel = FeedbackErrorLearning(m)
        plant = Plant(arm, stiff)
        with pytest.raises(PlantDiverged, match="non-finite at step") as info:
            run_movement(plant, tr, pd, m, learn=True, fel=fel, compiled_ok=compiled)
        assert np.all(np.isfinite(plant.state))
        np.testing.assert_allclose(plant.hand_position, tr.position[0], atol=1e-12)
        seen.append((info.value.step, info.value.time, fel.n_updates, m.lwpr.n_data))
    assert seen[0] == seen[1]
    step, time, n_updates, n_data = seen[0]
    assert 0 < step < 10 and time == pytest.approx(step * 1e-3)
    assert n_updates == n_data == step  # steps 1..step each learned the previous sample
    with pytest.raises(PlantDiverged) as info:
        run_movement(Plant(arm, stiff), tr, pd)
    assert info.value.step == step


def test_lwpr_compiled_path_equals_python_path_with_a_schedule(setup):
    """Objects switching mid-movement: the compiled movement (LWPR's kernels) and the Python
    path give the same record, bit for bit, and leave the plants alike."""
    import copy

    arm, tr, pd = setup
    heavy = MassSpringDamper(5.0, 7.0, 40.0, rest=(0.0, 0.35))
    sched = [(0.0, NullField()), (0.1, heavy), (0.2, CurlField(20.0))]
    a, b = _lwpr_model(), None
    rec0 = run_movement(Plant(arm, NullField()), tr, pd, environment_schedule=sched)
    a.start_session(rec0.x)
    b = copy.deepcopy(a)
    pa, pb = Plant(arm, NullField()), Plant(arm, NullField())
    for _ in range(2):
        ra = run_movement(pa, tr, pd, a, learn=True, environment_schedule=sched)
        rb = run_movement(pb, tr, pd, b, learn=True, environment_schedule=sched,
                          compiled_ok=False)
        for key in ("p", "v", "a", "F", "x", "tau_ff", "tau_fb", "q", "qd", "env_index"):
            np.testing.assert_array_equal(getattr(ra, key), getattr(rb, key), err_msg=key)
        np.testing.assert_array_equal(pa.state, pb.state)
        np.testing.assert_array_equal(pa.interaction_force, pb.interaction_force)
        assert pa.environment is pb.environment is sched[-1][1]
    assert a.lwpr.n_rfs == b.lwpr.n_rfs and a.size() > 0
    assert np.abs(ra.tau_ff).max() > 0


def test_pd_alone_is_the_python_loop_of_plant_steps(setup):
    """The compiled PD-alone movement is Plant.step driven by eq. 3.6, step by step."""
    arm, tr, pd = setup
    env = MassSpringDamper(5.0, 7.0, 4.0, rest=(0.0, 0.35)) + CurlField()
    rec = run_movement(Plant(arm, env), tr, pd)
    b = Plant(arm, env)
    q_d, qd_d, _ = arm.joint_trajectory(tr.position, tr.velocity, tr.acceleration)
    b.reset(q_d[0], qd_d[0])
    for i in range(len(tr)):
        np.testing.assert_array_equal(rec.F[i], b.interaction_force)
        np.testing.assert_array_equal(rec.q[i], b.q)
        t = pd.torque(q_d[i], qd_d[i], b.q, b.qd)
        np.testing.assert_array_equal(rec.tau_fb[i], t)
        b.step(t)


class _Raises(Recorder):
    """Raises from ``feedforward`` or ``learn`` at a given call."""

    def __init__(self, where: str, at: int) -> None:
        super().__init__()
        self.where, self.at, self.n = where, at, 0

    def _count(self, where: str) -> None:
        if where == self.where:
            self.n += 1
            if self.n == self.at:
                raise ZeroDivisionError(f"the model's {where} failed at call {self.n}")

    def feedforward(self, step: Step) -> np.ndarray:
        self._count("feedforward")
        return super().feedforward(step)

    def learn(self, step: Step, target: np.ndarray) -> None:
        self._count("learn")
        super().learn(step, target)


@pytest.mark.parametrize("where", ["feedforward", "learn"])
def test_an_exception_of_a_python_learner_is_raised_by_run_movement(setup, where):
    """The compiled loop calls a Python learner through the trampolines: the model's own
    exception reaches the caller, the movement stops at that step and the plant is left at
    the movement's start."""
    arm, tr, pd = setup
    plant = Plant(arm, CurlField(20.0))
    plant.reset(arm.inverse_kinematics(tr.position[0]) + 0.01)
    before = plant.state
    model = _Raises(where, 30)
    with pytest.raises(ZeroDivisionError, match=f"{where} failed at call 30"):
        run_movement(plant, tr, pd, model, learn=True, reset=False)
    np.testing.assert_array_equal(plant.state, before)
    assert model.n == 30
    n_ff = sum(c[0] == "ff" for c in model.calls)
    assert n_ff == (29 if where == "feedforward" else 30)


def test_joint_trajectory_memo_is_per_arm_geometry(setup):
    """A trajectory run again reuses its inverse kinematics, bit for bit, and an arm of
    another geometry on the same trajectory gets its own."""
    from motorlearn.arm import ArmParameters

    arm, tr, pd = setup
    other = TwoLinkArm(ArmParameters(l1=0.36, l2=0.34, lc1=0.16, lc2=0.2, m1=1.9, m2=1.6,
                                     I1=0.06, I2=0.05))  # fmt: skip
    a = run_movement(Plant(arm, NullField(), dt=0.001), tr, pd)
    b = run_movement(Plant(other, NullField(), dt=0.001), tr, pd)
    c = run_movement(Plant(arm, NullField(), dt=0.001), tr, pd)
    np.testing.assert_array_equal(a.q_d, np.asarray(arm.joint_trajectory(
        tr.position, tr.velocity, tr.acceleration)[0]))  # fmt: skip
    assert not np.array_equal(a.q_d, b.q_d)
    np.testing.assert_array_equal(a.q_d, c.q_d)
    np.testing.assert_array_equal(a.q, c.q)


# ------------------------------------------------ a compiled learner that is not built in
LMS_C = r"""
#include "contract.h"
/* state: W (2x8) row-major, b (2), learning rate, capacity, samples learned, refuse at */
enum { W = 0, B = 16, ETA = 18, CAP = 19, COUNT = 20, REFUSE = 21 };

static void predict(const double *s, const double *x, double *y) {
    for (int o = 0; o < 2; o++) {
        double acc = s[B + o];
        for (int j = 0; j < 8; j++) acc += s[W + 8 * o + j] * x[j];
        y[o] = acc;
    }
}

int lms_feedforward(void *state, const double *step, double *out, double *diag) {
    const double *s = state;
    predict(s, step + ML_STEP_X, out);
    diag[0] = s[B];
    return ML_OK;
}

int lms_learn(void *state, const double *step, const double *target) {
    double *s = state;
    double y[2];
    if (s[COUNT] >= s[CAP]) return ML_LEARN_GROW;
    if (s[REFUSE] > 0.0 && s[COUNT] + 1.0 == s[REFUSE]) return ML_LEARN_REFUSED;
    predict(s, step + ML_STEP_X, y);
    for (int o = 0; o < 2; o++) {
        double e = target[o] - y[o];
        for (int j = 0; j < 8; j++) s[W + 8 * o + j] += s[ETA] * e * step[ML_STEP_X + j];
        s[B + o] += s[ETA] * e;
    }
    s[COUNT] += 1.0;
    return ML_OK;
}

extern int PyGILState_Check(void);

/* PD alone but for a diagnostic: whether the loop holds the GIL while calling it */
int gil_feedforward(void *state, const double *step, double *out, double *diag) {
    out[0] = 0.0;
    out[1] = 0.0;
    diag[0] = PyGILState_Check();
    return ML_OK;
}

typedef struct _object PyObject;
extern PyObject *PyExc_ValueError;
extern void PyErr_SetString(PyObject *type, const char *message);
extern int PyGILState_Ensure(void);
extern void PyGILState_Release(int state);

/* fails at its 5th call with a Python exception, as the contract says (taking the GIL) */
int failing_feedforward(void *state, const double *step, double *out, double *diag) {
    double *calls = state;
    out[0] = 0.0;
    out[1] = 0.0;
    diag[0] = 0.0;
    calls[0] += 1.0;
    if (calls[0] < 5.0) return ML_OK;
    int gil = PyGILState_Ensure();
    PyErr_SetString(PyExc_ValueError, "the C learner failed at its 5th call");
    PyGILState_Release(gil);
    return ML_ERROR;
}
"""


class LMS(InverseModelBase):
    """The C learner above written in Python, same operations in the same order."""

    def __init__(self, eta: float, refuse_at: int = 0) -> None:
        self.W = [[0.0] * 8 for _ in range(2)]
        self.b = [0.0, 0.0]
        self.eta = eta
        self.count = 0
        self.refuse_at = refuse_at

    def _predict(self, x: np.ndarray) -> list[float]:
        y = []
        for o in range(2):
            acc = self.b[o]
            for j in range(8):
                acc += self.W[o][j] * float(x[j])
            y.append(acc)
        return y

    def feedforward(self, step: Step) -> np.ndarray:
        return np.array(self._predict(step.x))

    def learn(self, step: Step, target: np.ndarray) -> None:
        if self.refuse_at and self.count + 1 == self.refuse_at:
            raise ValueError(f"sample {self.count + 1} refused")
        y = self._predict(step.x)
        for o in range(2):
            e = float(target[o]) - y[o]
            for j in range(8):
                self.W[o][j] += self.eta * e * float(step.x[j])
            self.b[o] += self.eta * e
        self.count += 1

    def size(self) -> int:
        return 1

    def diagnostics(self) -> np.ndarray:
        return np.array([self.b[0]])


@pytest.fixture(scope="module")
def lms_library(tmp_path_factory):
    """The C learner, compiled into a shared library and loaded with ctypes."""
    import ctypes
    import shutil
    import subprocess
    from pathlib import Path

    import motorlearn.learning

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("lms")
    (d / "lms.c").write_text(LMS_C)
    include = Path(motorlearn.learning.__file__).parent
    subprocess.run([cc, "-shared", "-fPIC", "-O2", "-ffp-contract=off", f"-I{include}",
                    str(d / "lms.c"), "-o", str(d / "liblms.so")], check=True)
    return ctypes.CDLL(str(d / "liblms.so"))


class CompiledLMS(LMS):
    """The LMS learner whose compiled functions are the C library's; the state lives in a
    numpy array. Its capacity starts small, so the loop asks it to grow."""

    def __init__(self, lib, eta: float, capacity: int, refuse_at: int = 0) -> None:
        super().__init__(eta, refuse_at)
        self.lib = lib
        self.state = np.zeros(22)
        self.state[18] = eta
        self.state[19] = capacity
        self.state[21] = refuse_at
        self.grown = 0

    def compiled_learner(self):
        import ctypes

        from motorlearn.learning.compiled import CompiledLearner

        return CompiledLearner(ctypes.cast(self.lib.lms_feedforward, ctypes.c_void_p).value,
                               ctypes.cast(self.lib.lms_learn, ctypes.c_void_p).value,
                               self.state.ctypes.data, self.state, self._grow)

    def _grow(self):
        self.state = np.concatenate([self.state])  # new storage, as a growing learner has
        self.state[19] *= 2
        self.grown += 1
        return self.compiled_learner()

    def feedforward(self, step: Step) -> np.ndarray:
        raise AssertionError("the compiled loop called the Python feedforward")

    def learn(self, step: Step, target: np.ndarray) -> None:
        """The Python learn on the compiled state (the loop replays a refused sample here)."""
        self.count = int(self.state[20])
        super().learn(step, target)


def test_a_compiled_learner_from_c_runs_in_the_loop_bit_for_bit(setup, lms_library):
    """A learner written in C against contract.h, compiled by the test and passed to the loop
    by its functions' addresses, gives the record of the same learner written in Python, bit
    for bit, through the loop's requests to grow."""
    arm, tr, pd = setup
    env = CurlField(30.0)
    py, c = LMS(0.02), CompiledLMS(lms_library, 0.02, capacity=8)
    for learn in (True, True, False):
        rp = run_movement(Plant(arm, env), tr, pd, py, learn=learn)
        rc = run_movement(Plant(arm, env), tr, pd, c, learn=learn)
        for key in ("q", "qd", "p", "v", "a", "F", "tau_ff", "tau_fb", "x", "diagnostics"):
            np.testing.assert_array_equal(getattr(rc, key), getattr(rp, key), err_msg=key)
    assert np.abs(rp.tau_ff).max() > 0.01
    np.testing.assert_array_equal(c.state[:16].reshape(2, 8), np.array(py.W))
    np.testing.assert_array_equal(c.state[16:18], py.b)
    assert c.state[20] == py.count == 2 * (len(tr) - 1)
    assert c.grown == 7  # capacity 8 → 1024 for the 600 samples


def test_a_sample_the_compiled_learner_refuses_is_replayed_through_its_python_learn(
        setup, lms_library):
    """ML_LEARN_REFUSED: the loop replays the sample through the learner's Python learn, whose
    error reaches the caller; the plant is left at the movement's start."""
    arm, tr, pd = setup
    plant = Plant(arm, NullField())
    c = CompiledLMS(lms_library, 0.02, capacity=10_000, refuse_at=57)
    with pytest.raises(ValueError, match="sample 57 refused"):
        run_movement(plant, tr, pd, c, learn=True)
    assert c.state[20] == 56
    np.testing.assert_allclose(plant.hand_position, tr.position[0], atol=1e-12)


class GilProbe(InverseModelBase):
    """τ̂_FF = 0 from C (``feedforward``, a function of the library); its diagnostic says
    whether the GIL was held at each call (``gil_feedforward``)."""

    def __init__(self, lib, feedforward: str = "gil_feedforward") -> None:
        self.lib = lib
        self.name = feedforward
        self.calls = np.zeros(1)

    def compiled_learner(self):
        import ctypes

        from motorlearn.learning.compiled import CompiledLearner

        return CompiledLearner(ctypes.cast(getattr(self.lib, self.name), ctypes.c_void_p).value,
                               ctypes.cast(self.lib.lms_learn, ctypes.c_void_p).value,
                               self.calls.ctypes.data, self.calls)

    def size(self) -> int:
        return 0

    def diagnostics(self) -> np.ndarray:
        return np.array([-1.0])


def test_a_compiled_learner_is_called_without_the_gil(setup, lms_library):
    arm, tr, pd = setup
    rec = run_movement(Plant(arm, NullField()), tr, pd, GilProbe(lms_library))
    np.testing.assert_array_equal(rec.diagnostics, 0.0)
    np.testing.assert_array_equal(rec.tau_fb, run_movement(Plant(arm, NullField()), tr, pd).tau_fb)


def test_the_exception_a_compiled_learner_sets_with_ml_error_is_raised(setup, lms_library):
    arm, tr, pd = setup
    plant = Plant(arm, NullField())
    with pytest.raises(ValueError, match="failed at its 5th call"):
        run_movement(plant, tr, pd, GilProbe(lms_library, "failing_feedforward"))
    np.testing.assert_allclose(plant.hand_position, tr.position[0], atol=1e-12)


def test_a_compiled_learner_that_is_not_addresses_is_refused(setup):
    from motorlearn.learning.compiled import CompiledLearner

    class Bad(Recorder):
        def compiled_learner(self):
            return CompiledLearner(self.feedforward, self.learn, (), self)

    arm, tr, pd = setup
    with pytest.raises(TypeError, match="compiled_learner"):
        run_movement(Plant(arm, NullField()), tr, pd, Bad())
