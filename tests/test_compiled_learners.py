"""MOSAIC, HMM-MOSAIC and the global network run compiled in the control loop: their kernels
give exactly the records and the learned state of the per-step Python path, through dead-module
revivals, Baum-Welch windows and minibatch index draws (the parts served in Python), and
exactly what their per-step Python implementation gave before they were compiled."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from motorlearn.experiments.compare import _schedule, load_compare_config, make_model
from motorlearn.experiments.protocol import build_setup, make_plant, ou_desired
from motorlearn.learning import _contract
from motorlearn.learning.compiled import LEARN_GROW, LEARN_OK, step_row
from motorlearn.learning.interface import Step
from motorlearn.loop import run_movement

# revive and Baum-Welch often, so that a short movement exercises every Python-served part
CASES = {
    "mosaic3": {"revive_window": 300, "revive_usage": 0.3},
    "hmm_mosaic3": {"revive_window": 300, "revive_usage": 0.3, "em_window": 500},
    "global_network": {},
}
DURATION = 1.5

# tau_ff of the first learning movement (steps 700 and 1499, N·m) and the sum of |tau_ff| of
# the query movement, as the per-step Python implementation of each model computed them
# before the models were compiled (same scenario, same seeds; exact float64 values)
PINNED = {
    "mosaic3": (0.492966392015585, -0.15212363231567025, 5014.841703722194),
    "hmm_mosaic3": (0.567029272930544, 0.14817456881055838, 5076.328301655979),
    "global_network": (-2.2440887865227257, -1.0166869791142947, 5083.953439901428),
}


def _scenario(arch):
    from motorlearn.experiments import architectures as registry

    cfg = load_compare_config()
    table = registry.get(arch).table
    params = dict(cfg.params)
    params[table] = dict(params[table], **CASES[arch])
    cfg = dataclasses.replace(cfg, params=params)
    setup = build_setup(cfg.protocol, 0)
    rng = np.random.default_rng(0)
    traj = ou_desired(cfg.protocol, DURATION, rng)
    sched, ids = _schedule(DURATION, (0.3, 0.8), setup.objects, rng)
    plant = make_plant(cfg.protocol, setup.arm, setup.objects[ids[0]])
    return cfg, setup, traj, sched, plant


def _run(arch, compiled, forbid_python=False):
    cfg, setup, traj, sched, plant = _scenario(arch)
    ctrl = setup.base.scaled(4.0)
    model = make_model(arch, cfg, 0)
    model.start_session(run_movement(plant, traj, ctrl, None).x)
    if forbid_python:  # the compiled path must not call the per-step Python methods
        def boom(*a, **k):
            raise AssertionError("the compiled path called a Python method per step")
        model.feedforward = boom
        model.learn = boom
    recs = [run_movement(plant, traj, ctrl, model, learn=True, environment_schedule=sched,
                         compiled_ok=compiled) for _ in range(2)]
    recs.append(run_movement(plant, traj, ctrl, model, learn=False, environment_schedule=sched,
                             compiled_ok=compiled))
    return model, recs, plant


@pytest.mark.parametrize("arch", list(CASES))
def test_compiled_path_equals_python_path_bit_for_bit(arch):
    mc, rc, pc = _run(arch, True, forbid_python=True)
    mp, rp, pp = _run(arch, False)
    assert mc.compiled_learner() is not None
    for a, b in zip(rc, rp, strict=True):
        for key in ("q", "qd", "p", "v", "a", "F", "tau_ff", "tau_fb", "x", "diagnostics"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    for x, y in zip(mc.kernel_state(), mp.kernel_state(), strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(pc.state, pp.state)
    if arch != "global_network":
        assert mc.revivals == mp.revivals and len(mc.revivals) > 0  # revivals were served
        assert mc.sigma2 == mp.sigma2
    if arch == "hmm_mosaic3":
        assert len(mc.em_history) == len(mp.em_history) > 0  # Baum-Welch windows were served
        np.testing.assert_array_equal(mc.transmat, mp.transmat)
    if arch == "global_network":
        assert mc.n_updates == mp.n_updates > 64  # more Adam steps than one queue of draws
    key = (float(rc[0].tau_ff[700, 0]), float(rc[0].tau_ff[1499, 1]),
           float(np.abs(rc[2].tau_ff).sum()))
    if arch == "global_network":
        # its minibatch gradients are matrix products through BLAS, whose kernel OpenBLAS
        # chooses for the CPU at run time: the summation order, so the last bits, vary by
        # machine (both paths use the same products, hence the exact comparisons above)
        assert key == pytest.approx(PINNED[arch], rel=1e-12, abs=0.0)
    else:
        assert key == PINNED[arch]


@pytest.mark.parametrize("arch", list(CASES))
def test_contract_functions_equal_the_python_methods_bit_for_bit(arch):
    """Each learner's two C functions, called through their addresses as the loop calls them
    (LEARN_GROW served by the handle's ``grow``), give exactly the commands, diagnostics and
    learned state of its Python methods on the steps of a PD-only movement."""
    cfg, setup, traj, _sched, plant = _scenario(arch)
    rec = run_movement(plant, traj, setup.base.scaled(4.0), None)
    n = 600
    tau = rec.tau_ff + rec.tau_fb
    steps = [Step(x=rec.x[t], q=rec.q[t], qd=rec.qd[t],
                  tau_prev=tau[t - 1] if t else np.zeros(2), dt=plant.dt) for t in range(n)]
    rows = [step_row(s, np.zeros(_contract.STEP_SIZE)) for s in steps]
    python, compiled = make_model(arch, cfg, 0), make_model(arch, cfg, 0)
    for m in (python, compiled):
        m.start_session(rec.x)
    k = len(compiled.diagnostics())
    grows = 0
    for movement in range(3):  # two learning movements, then one without learning
        python.start_movement()
        compiled.start_movement()
        handle = compiled.compiled_learner()
        prev_p = prev_c = None
        for t in range(n):
            ff = python.feedforward(steps[t])
            out, diag = np.zeros(2), np.zeros(k)
            assert _contract.call_feedforward(handle, rows[t], out, diag) == _contract.OK
            np.testing.assert_array_equal(out, ff, err_msg=f"movement {movement}, step {t}")
            np.testing.assert_array_equal(diag, python.diagnostics())
            if movement < 2 and t > 0:
                python.learn(steps[t - 1], prev_p + rec.tau_fb[t])
                target = prev_c + rec.tau_fb[t]
                code = _contract.call_learn(handle, rows[t - 1], target)
                if code == LEARN_GROW:
                    grows += 1
                    handle = handle.grow()
                    code = _contract.call_learn(handle, rows[t - 1], target)
                assert code == LEARN_OK
            prev_p, prev_c = ff, out
    assert grows > 0  # the parts served in Python were reached
    for x, y in zip(compiled.kernel_state(), python.kernel_state(), strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(compiled.kernel_state()[1], make_model(arch, cfg, 0).kernel_state()[1])


def test_lwpr_with_and_without_the_force_alternating_in_one_process():
    """The 8-input model and the 6-input ablation, run compiled one after the other in one
    process, each give the records of its own per-step Python path: the loop's LWPR entries
    run code specialised per input dimension, and each model gets its own."""
    cfg = load_compare_config()
    setup = build_setup(cfg.protocol, 0)
    traj = ou_desired(cfg.protocol, DURATION, np.random.default_rng(0))
    plant = make_plant(cfg.protocol, setup.arm, setup.objects[2])
    ctrl = setup.base.scaled(4.0)

    def run(arch, compiled):
        model = make_model(arch, cfg, 0)
        model.start_session(run_movement(plant, traj, ctrl, None).x)
        return [run_movement(plant, traj, ctrl, model, learn=learn, compiled_ok=compiled)
                for learn in (True, False)]  # fmt: skip

    sizes = {}
    for arch in ("lwpr", "lwpr_no_force", "lwpr", "lwpr_no_force"):
        compiled = run(arch, True)
        python = run(arch, False)
        for a, b in zip(compiled, python, strict=True):
            for key in ("q", "p", "F", "tau_ff", "tau_fb", "x"):
                np.testing.assert_array_equal(getattr(a, key), getattr(b, key),
                                              err_msg=f"{arch}: {key}")  # fmt: skip
        assert np.abs(compiled[1].tau_ff).sum() > 0.0  # the model learned something
        sizes.setdefault(arch, []).append(float(np.abs(compiled[1].tau_ff).sum()))
    assert sizes["lwpr"][0] == sizes["lwpr"][1]
    assert sizes["lwpr_no_force"][0] == sizes["lwpr_no_force"][1]
    assert sizes["lwpr"][0] != sizes["lwpr_no_force"][0]
