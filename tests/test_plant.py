"""Plant (eqs. 2.1 + 3.1): energy conservation, the exact mass coupling, the interaction force,
inverse dynamics, integrator convergence order and validation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motorlearn.arm import PRESETS, ArmParameters, TwoLinkArm
from motorlearn.environment import CurlField, MassSpringDamper, NullField
from motorlearn.simulation import Plant

ARM = TwoLinkArm()
Q0 = ARM.inverse_kinematics([0.05, 0.42])


@pytest.mark.parametrize(
    "env",
    [
        NullField(),
        MassSpringDamper(3.0, 0.0, 20.0, rest=(0.0, 0.45)),
        CurlField(40.0),
        MassSpringDamper([[2.0, 0.5], [0.5, 1.0]], 0.0, [[10.0, 3.0], [3.0, 6.0]], rest=(0.1, 0.4))
        + CurlField(-25.0),
    ],
    ids=["arm", "mass-spring", "curl", "anisotropic+curl"],
)
def test_energy_is_conserved_without_torque_and_friction(env):
    plant = Plant(ARM, env, dt=1e-3)
    plant.reset(Q0, (2.0, -3.0))
    e0 = plant.energy()
    energies = []
    for _ in range(2000):
        plant.step(np.zeros(2))
        energies.append(plant.energy())
    drift = np.max(np.abs(np.array(energies) - e0)) / e0
    assert e0 > 0.1
    assert drift < 2e-7, drift  # RK4 truncation at 1 ms; a physical leak would be ≫ 1e-3


def test_damping_dissipates_energy():
    plant = Plant(ARM, MassSpringDamper(1.0, 2.0, 8.0, rest=(0.0, 0.45)))
    plant.reset(Q0, (2.0, -3.0))
    e = [plant.energy()]
    for _ in range(500):
        plant.step(np.zeros(2))
        e.append(plant.energy())
    assert np.all(np.diff(e) <= 1e-12) and e[-1] < 0.9 * e[0]


def _arm_with_point_mass(par: ArmParameters, m: float) -> ArmParameters:
    """Link 2 carrying a point mass m at the hand: the same rigid body, lumped."""
    m2 = par.m2 + m
    lc2 = (par.m2 * par.lc2 + m * par.l2) / m2
    I2 = par.I2 + par.m2 * (par.lc2 - lc2) ** 2 + m * (par.l2 - lc2) ** 2
    return ArmParameters(par.l1, par.l2, par.lc1, lc2, par.m1, m2, par.I1, I2)


def test_object_mass_couples_exactly_like_a_point_mass_at_the_hand():
    """An isotropic object mass M = m·I₂ with B = K = 0 is a point mass rigidly held at the
    hand: the coupled plant must equal the arm whose forearm carries that mass."""
    m = 5.0
    plant = Plant(ARM, MassSpringDamper(m, 0.0, 0.0))
    lumped = Plant(TwoLinkArm(_arm_with_point_mass(PRESETS["shadmehr1994"], m)), NullField())
    rng = np.random.default_rng(5)
    q = np.column_stack([rng.uniform(0, 1.5, 40), rng.uniform(0.2, 2.8, 40)])
    qd = rng.uniform(-3, 3, (40, 2))
    tau = rng.uniform(-10, 10, (40, 2))
    np.testing.assert_allclose(
        plant.forward_dynamics(q, qd, tau),
        lumped.forward_dynamics(q, qd, tau),
        rtol=1e-10,
        atol=1e-10,
    )
    # and the hand acceleration depends on the torque of the same step (no lag)
    for p in (plant, lumped):
        p.reset(Q0, (0.5, 0.5))
    for k in range(300):
        t = np.array([np.sin(0.02 * k), np.cos(0.03 * k)]) * 3.0
        plant.step(t)
        lumped.step(t)
    np.testing.assert_allclose(plant.state, lumped.state, atol=1e-10)
    np.testing.assert_allclose(plant.hand_acceleration, lumped.hand_acceleration, atol=1e-8)
    np.testing.assert_allclose(plant.interaction_force, m * plant.hand_acceleration, atol=1e-12)


def test_static_coupling_hand_acceleration_from_a_torque():
    """Arm at rest holding mass m: the hand acceleration is J (I + JᵀmJ)⁻¹ τ."""
    m = 8.0
    plant = Plant(ARM, MassSpringDamper(m, 3.0, 1.0, rest=ARM.forward_kinematics(Q0)))
    tau = np.array([2.0, -1.0])
    qdd = plant.forward_dynamics(Q0, np.zeros(2), tau)
    J = ARM.jacobian(Q0)
    expected = np.linalg.solve(ARM.inertia(Q0) + m * J.T @ J, tau)
    np.testing.assert_allclose(qdd, expected, rtol=1e-12)
    # the arm alone would accelerate much faster: the mass is felt at the same instant
    alone = np.linalg.solve(ARM.inertia(Q0), tau)
    assert np.linalg.norm(J @ qdd) < 0.5 * np.linalg.norm(J @ alone)


def test_interaction_force_is_the_environment_force_at_the_end_of_the_step():
    env = MassSpringDamper(5.0, 7.0, 4.0, rest=(0.0, 0.45)) + CurlField(40.0)
    plant = Plant(ARM, env)
    plant.reset(Q0, (1.0, -0.5))
    for _ in range(50):
        plant.step(np.array([1.5, 0.7]))
    p, v = ARM.hand_state(plant.q, plant.qd)
    np.testing.assert_allclose(plant.hand_position, p, atol=1e-15)
    np.testing.assert_allclose(plant.hand_velocity, v, atol=1e-14)
    qdd = plant.forward_dynamics(plant.q, plant.qd, np.array([1.5, 0.7]))
    a = ARM.hand_state(plant.q, plant.qd, qdd)[2]
    np.testing.assert_allclose(plant.hand_acceleration, a, atol=1e-12)
    np.testing.assert_allclose(plant.interaction_force, env.force(p, v, a), atol=1e-12)
    assert plant.time == pytest.approx(0.05)


def test_inverse_dynamics_inverts_forward_dynamics():
    plant = Plant(
        TwoLinkArm("motornet"), MassSpringDamper(8.0, 3.0, 1.0, rest=(0.0, 0.4)) + CurlField()
    )
    rng = np.random.default_rng(6)
    q = np.column_stack([rng.uniform(0, 1.5, 30), rng.uniform(0.2, 2.8, 30)])
    qd = rng.uniform(-3, 3, (30, 2))
    tau = rng.uniform(-10, 10, (30, 2))
    qdd = plant.forward_dynamics(q, qd, tau)
    np.testing.assert_allclose(plant.inverse_dynamics(q, qd, qdd), tau, atol=1e-10)


def _final_state(method: str, substeps: int, env) -> np.ndarray:
    plant = Plant(ARM, env, dt=0.01, method=method, substeps=substeps)
    plant.reset(Q0, (1.0, -1.0))
    taus = np.column_stack([np.linspace(0.0, 2.0, 50), np.linspace(1.0, -1.0, 50)])
    plant.rollout(taus)
    return plant.state


@pytest.mark.parametrize(
    ("method", "order"), [("rk4", 4), ("semi_implicit_euler", 1), ("euler", 1)]
)
def test_integrator_convergence_order(method, order):
    env = MassSpringDamper(2.0, 1.0, 10.0, rest=(0.0, 0.45)) + CurlField(20.0)
    ref = _final_state("rk4", 256, env)
    errs = [np.abs(_final_state(method, k, env) - ref).max() for k in (4, 8, 16)]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    expected = 2.0**order
    assert np.all(np.abs(np.log2(ratios) - order) < 0.25), (errs, ratios, expected)


def test_rollout_equals_repeated_steps():
    env = MassSpringDamper(1.0, 2.0, 8.0, rest=(0.0, 0.45))
    a = Plant(ARM, env)
    b = Plant(ARM, env)
    a.reset(Q0, (0.3, 0.1))
    b.reset(Q0, (0.3, 0.1))
    taus = np.random.default_rng(7).normal(0, 2, (100, 2))
    states, out = a.rollout(taus)
    for t in taus:
        b.step(t)
    np.testing.assert_array_equal(states[-1], b.state)
    np.testing.assert_array_equal(out[-1, 6:], b.interaction_force)
    assert a.time == pytest.approx(b.time)


def test_bad_arguments_are_refused_and_change_nothing():
    with pytest.raises(ValueError, match="method"):
        Plant(ARM, NullField(), method="rk5")
    with pytest.raises(ValueError, match="dt"):
        Plant(ARM, NullField(), dt=0.0)
    with pytest.raises(ValueError, match="substeps"):
        Plant(ARM, NullField(), substeps=0)
    plant = Plant(ARM, NullField())
    plant.reset(Q0, (0.1, 0.2))
    before = (plant.state, plant.time, plant.interaction_force)
    for bad in ([1.0], [np.nan, 0.0], "x"):
        with pytest.raises(ValueError, match="tau"):
            plant.step(bad)
    with pytest.raises(ValueError, match="qd"):
        plant.reset(Q0, (np.inf, 0.0))
    np.testing.assert_array_equal(plant.state, before[0])
    assert plant.time == before[1]
    json.dumps(plant.to_dict())


def test_the_compiled_step_is_rk4_of_the_coupled_equations_in_numpy():
    """20 RK4 steps of the compiled plant against RK4 written here with numpy over the arm's
    matrices: (I + JᵀMJ) θ̈ = τ − C θ̇ − Jᵀ (M J̇ θ̇ + B J θ̇ + K (p − p₀)) (eqs. 2.1, 3.1)."""
    from motorlearn.environment import OBJECTS

    env = OBJECTS[2].with_rest((0, 0.45)) + CurlField()
    M, B, K, rest = (np.asarray(m, dtype=float) for m in (env.M, env.B, env.K, env.rest))
    tau = np.array([1.0, -0.5])

    def accel(x):
        q, w = x[:2], x[2:]
        J, Jd = ARM.jacobian(q), ARM.jacobian_dot(q, w)
        g = M @ (Jd @ w) + B @ (J @ w) + K @ (ARM.forward_kinematics(q) - rest)
        A = ARM.inertia(q) + J.T @ M @ J
        return np.concatenate([w, np.linalg.solve(A, tau - ARM.coriolis(q, w) @ w - J.T @ g)])

    h = 1e-3
    x = np.concatenate([Q0, [0.5, -0.5]])
    pl = Plant(ARM, env, dt=h)
    pl.reset(Q0, (0.5, -0.5))
    for _ in range(20):
        k1 = accel(x)
        k2 = accel(x + 0.5 * h * k1)
        k3 = accel(x + 0.5 * h * k2)
        k4 = accel(x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        pl.step(tau)
    np.testing.assert_allclose(pl.state, x, rtol=1e-12, atol=1e-14)
    assert np.abs(pl.state - np.concatenate([Q0, [0.5, -0.5]])).max() > 1e-3


def test_switching_the_environment_updates_the_physics():
    a = Plant(ARM, NullField())
    b = Plant(ARM, MassSpringDamper(5.0, 7.0, 4.0, rest=(0.0, 0.45)))
    for p in (a, b):
        p.reset(Q0, (0.4, -0.2))
    a.environment = MassSpringDamper(5.0, 7.0, 4.0, rest=(0.0, 0.45))
    np.testing.assert_array_equal(a.interaction_force, b.interaction_force)
    for _ in range(30):
        a.step(np.array([0.5, 0.2]))
        b.step(np.array([0.5, 0.2]))
    np.testing.assert_array_equal(a.state, b.state)
    with pytest.raises(ValueError, match="environment"):
        a.environment = "object 2"
    np.testing.assert_array_equal(a.env_M, 5.0 * np.eye(2))


def _reach():
    from motorlearn.trajectory import minimum_jerk

    tr = minimum_jerk((0.0, 0.35), (0.0, 0.55), 1.2, 1e-3)
    q, qd, qdd = ARM.joint_trajectory(tr.position, tr.velocity, tr.acceleration)
    return tr, q, qd, qdd


def test_pd_alone_hooks_clockwise_in_the_curl_field():
    """Forward reach under the clockwise field: PD alone is pushed to the right (+x) by
    centimetres; in the null field it stays within millimetres of the straight line."""
    from motorlearn.control import JointPD
    from motorlearn.loop import run_movement

    tr, _, _, _ = _reach()
    pd = JointPD.from_preset("lonini2009_stable")
    dev = {}
    for name, env in (("field", CurlField(40.0)), ("null", NullField())):
        rec = run_movement(Plant(ARM, env), tr, pd)
        dev[name] = rec.p[:, 0]  # the straight path is x = 0
    assert dev["field"].max() > 0.01 and dev["field"].max() > 5 * abs(dev["field"].min())
    assert np.abs(dev["null"]).max() < 0.2 * dev["field"].max()


def test_exact_inverse_dynamics_feedforward_tracks_the_reach():
    """τ_FF = inverse dynamics of arm + field along the desired trajectory (what a perfect
    inverse model would output) leaves only the zero-order-hold error."""
    from motorlearn.control import JointPD

    tr, q_d, qd_d, qdd_d = _reach()
    plant = Plant(ARM, CurlField(40.0))
    ff = plant.inverse_dynamics(q_d, qd_d, qdd_d)
    pd = JointPD.from_preset("lonini2009_stable")
    errs = {}
    # torque sampled at t_i and held over [t_i, t_i + dt] lags by dt/2; the interval mean does not
    for name, f in (
        ("sampled", ff),
        ("interval mean", np.vstack([0.5 * (ff[:-1] + ff[1:]), ff[-1:]])),
    ):
        plant.reset(q_d[0], qd_d[0])
        p = []
        for i in range(len(tr)):
            p.append(plant.hand_position)
            tau_fb = pd.torque(q_d[i], qd_d[i], plant.q, plant.qd)
            assert np.abs(tau_fb).max() < 0.005 * np.abs(ff).max()
            plant.step(f[i] + tau_fb)
        errs[name] = np.linalg.norm(np.array(p) - tr.position, axis=1).max()
    assert errs["sampled"] < 1e-3  # vs ~17 cm with PD alone
    assert errs["interval mean"] < 1e-5


def test_pickled_plant_continues_identically():
    import pickle

    plant = Plant(ARM, MassSpringDamper(5.0, 7.0, 4.0, rest=(0.0, 0.45)) + CurlField())
    plant.reset(Q0, (0.2, 0.1))
    plant.step(np.array([1.0, -1.0]))
    copy = pickle.loads(pickle.dumps(plant))
    for p in (plant, copy):
        for _ in range(10):
            p.step(np.array([0.5, 0.5]))
    np.testing.assert_array_equal(copy.state, plant.state)
    np.testing.assert_array_equal(copy.interaction_force, plant.interaction_force)
    assert not copy.arm.shoulder.flags.writeable


def test_a_diverging_step_raises_plant_diverged_and_changes_nothing():
    """A spring far too stiff for the 1 ms RK4 step: the step that would leave the finite
    numbers raises PlantDiverged (caught by name) and leaves the plant where it was."""
    from motorlearn.errors import PlantDiverged

    plant = Plant(ARM, MassSpringDamper(1.0, 0.0, 1e8, rest=(0.05, 0.35)))
    plant.reset(Q0)
    with pytest.raises(PlantDiverged, match="non-finite") as info:
        for _ in range(100):
            before = (plant.state, plant.interaction_force, plant.time)
            plant.step(np.zeros(2))
    assert np.all(np.isfinite(before[0]))
    np.testing.assert_array_equal(plant.state, before[0])
    np.testing.assert_array_equal(plant.interaction_force, before[1])
    assert plant.time == before[2] == info.value.time


def test_advance_takes_over_steps_with_the_clock_of_step():
    """A movement integrated outside step() and handed over with advance() leaves the plant
    exactly as the same number of step() calls, its clock included (one addition of dt per
    step, with its rounding)."""
    a = Plant(ARM, CurlField(20.0), dt=1e-3)
    b = Plant(ARM, CurlField(20.0), dt=1e-3)
    for p in (a, b):
        p.reset(Q0, (0.5, -0.2))
    tau = np.array([0.3, -0.1])
    for _ in range(2345):
        a.step(tau)
    meas = np.concatenate([a.hand_position, a.hand_velocity, a.hand_acceleration,
                           a.interaction_force])  # fmt: skip
    b.advance(a.state, meas, tau, 2345)
    assert b.time == a.time
    assert b.time != 2345 * 1e-3  # (the rounding of 2345 additions, not of one product)
    np.testing.assert_array_equal(b.state, a.state)
