"""Tests of ftrobot.studies.best_k: the scale-free K and K at its best configuration."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftrobot.arm.model import load_arm
from ftrobot.jacobian.fault_tolerance import fault_tolerance
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.studies.best_k import best_k, scale_free_weights, scale_jacobians

from conftest import table_i_urdf


def test_scaled_k_is_k_of_the_arm_with_lengths_over_r_max(tmp_path: Path) -> None:
    r = 9.4
    arm = load_arm(table_i_urdf(tmp_path, "big"), "tool")
    small = load_arm(table_i_urdf(tmp_path, "small", 1 / r), "tool")
    for q in arm.random_configurations(5, np.random.default_rng(1)):
        scaled = scale_jacobians(arm.jacobian(q)[None], r)[0]
        assert fault_tolerance(scaled).k == pytest.approx(small.k(q), rel=1e-9, abs=1e-12)
        weighted = scale_free_weights(r)[:, None] * arm.jacobian(q)
        assert fault_tolerance(weighted).k == pytest.approx(small.k(q), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("task", ["pose", "position"])
def test_best_k_is_no_worse_than_the_design_point_and_the_samples(
    tmp_path: Path, task: str
) -> None:
    arm = load_arm(table_i_urdf(tmp_path, "robot"), "tool")
    engine = BatchEngine(arm)
    qs = arm.random_configurations(50, np.random.default_rng(3))
    _, _, jac = engine.fk_jacobian(qs)
    r_max = 9.4
    best = best_k(engine, task, qs, jac, r_max, starts=2, maxiter=40)  # type: ignore[arg-type]
    rows = slice(0, 6) if task == "pose" else slice(0, 3)
    sampled = max(fault_tolerance(j[rows]).k for j in jac)
    assert best.k >= max(arm.k(arm.design_q, task), sampled - 1e-12)  # type: ignore[arg-type]
    assert best.k == arm.k(np.array(best.q), task)  # type: ignore[arg-type]
    assert arm.within_limits(best.q) and arm.within_limits(best.q_scaled)
    if task == "position":  # exact: only linear rows, all divided by R_max
        assert best.k_scaled == best.k / r_max and best.q_scaled == best.q
    else:
        w = scale_free_weights(r_max)[:, None]
        assert best.k_scaled == fault_tolerance(w * arm.jacobian(np.array(best.q_scaled))).k
